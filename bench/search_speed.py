"""Nodes per second of recall's recovery search, beside Fast Downward's.

    python bench/search_speed.py DIR                  # every DIR/*.kb, guided and unguided
    python bench/search_speed.py DIR --only peg --limit 20
    python bench/search_speed.py DIR --profile        # where the search time goes
    python bench/search_speed.py DIR --fd             # lama-first's own search speed too

DIR holds situation files and `episodes.sqlite` with the episode learned
from the paper's training case (`bench/recover.py --campaign --keep DIR`
writes one; `--store` names another). Every situation is loaded and
recovered in this one process, guided (the stored episode, the complete
fallback when it does not fit) and unguided (the fallback alone), exactly
as `recall recover S.kb --json [--unguided]` runs them: the figures are
that command's `expanded`, `generated` and `search_seconds` (from just
before the skeleton is instantiated to the end of the last search), so
start-up, the kb load and the grounding are left out.

`--profile` runs the same searches again under cProfile and prints the
share of the profiled search time spent in each main cost centre
(cumulative time, so a centre includes what it calls; centres may nest).

`--fd` writes each situation's recovery problem as PDDL (`recall pddl
--situation`), runs lama-first on it, and reads Fast Downward's own
"Expanded N state(s)" and "Search time" lines: nodes per second of its
search alone, the same measure as recall's. Its search time is printed in
10 ms steps, so the comparison is made on the totals. The machine may be
shared: read the ratios, taken in the same run.
"""
from __future__ import annotations

import argparse
import cProfile
import json
import pstats
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.plan import fd_script  # noqa: E402
from bench.recover import child_env  # noqa: E402
from recall.kb.episodes.recovery import RecoveryProblem, SkeletonSearch, instantiate  # noqa: E402
from recall.kb.episodes.service import NoEpisode, recover_situation, situation_from_file  # noqa: E402
from recall.kb.episodes.situations import write_recovery_pddl  # noqa: E402
from recall.kb.episodes.store import EpisodeStore  # noqa: E402
from recall.kb.planning.estimates import AssemblyEstimate  # noqa: E402
from recall.kb.planning.grounding import match_ground  # noqa: E402
from recall.kb.planning.search import best_first  # noqa: E402
from recall.kb.planning.task import GroundTask  # noqa: E402

# (name, the functions whose cumulative time it is)
CENTRES = (
    ("successors", (GroundTask.successors,)),
    ("signatures", (GroundTask.child_signature, GroundTask.signature)),
    ("estimate", (AssemblyEstimate.__call__,)),
    ("goal test", (RecoveryProblem.reached,)),
    ("features", (SkeletonSearch.score,)),
    ("skeleton match", (match_ground,)),
    ("skeleton rest", (SkeletonSearch.heads, SkeletonSearch.rest_key, SkeletonSearch.capacity,
                       SkeletonSearch.length)),
    ("skeleton set-up", (SkeletonSearch.__init__,)),
    ("instantiate", (instantiate,)),
)
# the timed window: the instantiation, the skeleton search and the fallback rounds
SEARCHES = (instantiate, SkeletonSearch.__init__, SkeletonSearch.run, best_first)


def situations(directory: Path, only: str | None, limit: int | None) -> list[Path]:
    paths = sorted(p for p in directory.glob("*.kb") if not only or re.search(only, p.stem))
    return paths[:limit] if limit else paths


def search(path: Path, store: EpisodeStore, guided: bool, budget: int) -> dict:
    engine, domain, situation = situation_from_file(str(path))
    try:
        result, _ = recover_situation(engine, domain, situation, store, guided=guided, budget=budget)
    except NoEpisode:                 # `recall recover` exits 3: no search ran
        return {"expanded": 0, "generated": 0, "seconds": 0.0, "length": 0, "solved": False, "optimal": False,
                "solved_by": None}
    return {"expanded": result.expanded, "generated": result.generated, "seconds": result.search_seconds,
            "length": result.length, "solved": result.solved, "optimal": result.optimal,
            "solved_by": result.solved_by}


def lama(path: Path, fd: str, timeout: float) -> dict | None:
    """lama-first's own expansions and search time on the situation's recovery PDDL."""
    engine, _, situation = situation_from_file(str(path))
    with tempfile.TemporaryDirectory() as tmp:
        dom, prob = write_recovery_pddl(engine, situation, tmp)
        try:
            out = subprocess.run([sys.executable, fd, "--alias", "lama-first", str(dom), str(prob)], cwd=tmp,
                                 capture_output=True, text=True, timeout=timeout, env=child_env()).stdout
        except subprocess.TimeoutExpired:
            return None
    expanded = re.findall(r"Expanded (\d+) state", out)
    secs = re.findall(r"Search time: ([\d.]+)s", out)
    if not expanded or not secs:
        return None
    return {"expanded": int(expanded[-1]), "seconds": float(secs[-1])}


def rate(nodes: int, seconds: float) -> float:
    return nodes / seconds if seconds > 0 else 0.0


def profile(paths: list[Path], store: EpisodeStore, budget: int) -> None:
    prof = cProfile.Profile()
    for path in paths:
        engine, domain, situation = situation_from_file(str(path))
        for guided in (True, False):
            prof.enable()
            try:
                recover_situation(engine, domain, situation, store, guided=guided, budget=budget)
            except NoEpisode:
                pass
            prof.disable()
    stats = pstats.Stats(prof).stats          # (file, line, name) -> (cc, nc, tottime, cumtime, callers)

    def cumulative(functions: tuple) -> float:
        keys = {(f.__code__.co_filename, f.__code__.co_firstlineno, f.__code__.co_name) for f in functions}
        return sum(v[3] for k, v in stats.items() if k in keys)

    total = cumulative(SEARCHES)
    print(f"\nwhere the search time goes (cProfile, cumulative; {total:.2f} s profiled in the searches)")
    for label, targets in CENTRES:
        t = cumulative(targets)
        print(f"  {label:<16}{t:8.2f} s {100 * t / total if total else 0:6.1f} %")
    own = sorted(((v[2], f"{Path(k[0]).name}:{k[2]}") for k, v in stats.items()), reverse=True)[:12]
    print("  largest own times: " + ", ".join(f"{name} {t:.2f} s" for t, name in own))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=Path, help="situation files and episodes.sqlite")
    ap.add_argument("--store", type=Path, help="the episode store (default DIR/episodes.sqlite)")
    ap.add_argument("--only", help="a regular expression the situation names must match")
    ap.add_argument("--limit", type=int, help="the first N situations only")
    ap.add_argument("--budget", type=int, default=20_000, help="node budget per search (default 20000)")
    ap.add_argument("--profile", action="store_true", help="the share of time in the main cost centres")
    ap.add_argument("--fd", action="store_true", help="lama-first's search speed on the same situations")
    ap.add_argument("--fd-timeout", type=float, default=60.0, help="seconds per lama-first run (default 60)")
    ap.add_argument("--json", action="store_true", help="one JSON object with every row and the totals")
    args = ap.parse_args()
    store_file = args.store or args.dir / "episodes.sqlite"
    if not store_file.exists():
        print(f"search_speed: no episode store at {store_file}", file=sys.stderr)
        return 2
    paths = situations(args.dir, args.only, args.limit)
    if not paths:
        print(f"search_speed: no situation files in {args.dir}", file=sys.stderr)
        return 2
    fd = fd_script() if args.fd else None
    if args.fd and fd is None:
        print("search_speed: Fast Downward not installed (pip install up-fast-downward)", file=sys.stderr)
    rows = []
    show = not args.json
    if show:
        print(f"{'situation':<34}{'guided':>8}{'gen':>8}{'s':>8}{'nodes/s':>9}"
              f"{'unguided':>10}{'gen':>8}{'s':>8}{'nodes/s':>9}" + (f"{'lama':>8}{'s':>7}" if fd else ""))
    t0 = time.perf_counter()
    with EpisodeStore(store_file, readonly=True) as store:
        for path in paths:
            g = search(path, store, True, args.budget)
            u = search(path, store, False, args.budget)
            f = lama(path, fd, args.fd_timeout) if fd else None
            rows.append({"name": path.stem, "guided": g, "unguided": u, "lama": f})
            if show:
                print(f"{path.stem:<34}{g['expanded']:>8}{g['generated']:>8}{g['seconds']:>8.3f}"
                      f"{rate(g['expanded'], g['seconds']):>9,.0f}{u['expanded']:>10}{u['generated']:>8}"
                      f"{u['seconds']:>8.3f}{rate(u['expanded'], u['seconds']):>9,.0f}"
                      + (f"{f['expanded']:>8}{f['seconds']:>7.2f}" if f else ("       -" if fd else "")),
                      flush=True)
        totals = {}
        for kind in ("guided", "unguided"):
            n = sum(r[kind]["expanded"] for r in rows)
            gen = sum(r[kind]["generated"] for r in rows)
            s = sum(r[kind]["seconds"] for r in rows)
            totals[kind] = {"expanded": n, "generated": gen, "seconds": s, "nodes_per_s": rate(n, s),
                            "solved": sum(r[kind]["solved"] for r in rows),
                            "length": sum(r[kind]["length"] for r in rows if r[kind]["solved"])}
        both = [r for r in rows if r["lama"]]
        if both:
            n = sum(r["lama"]["expanded"] for r in both)
            s = sum(r["lama"]["seconds"] for r in both)
            mine_n = sum(r["guided"]["expanded"] for r in both)
            mine_s = sum(r["guided"]["seconds"] for r in both)
            totals["lama"] = {"expanded": n, "seconds": s, "nodes_per_s": rate(n, s), "situations": len(both),
                              "guided_nodes_per_s": rate(mine_n, mine_s)}
        if args.json:
            print(json.dumps({"rows": rows, "totals": totals}, indent=1))
        else:
            print(f"\n{len(rows)} situations in {time.perf_counter() - t0:.1f} s (kb loads included)")
            for kind in ("guided", "unguided"):
                t = totals[kind]
                print(f"  {kind:<9} {t['expanded']} nodes ({t['generated']} generated) in {t['seconds']:.2f} s: "
                      f"{t['nodes_per_s']:,.0f} nodes/s; solved {t['solved']}, plan steps {t['length']}")
            if "lama" in totals:
                t = totals["lama"]
                print(f"  lama-first {t['expanded']} nodes in {t['seconds']:.2f} s: {t['nodes_per_s']:,.0f} nodes/s "
                      f"(its own search time, {t['situations']} situations); recall guided on the same: "
                      f"{t['guided_nodes_per_s']:,.0f} nodes/s, "
                      f"ratio {t['guided_nodes_per_s'] / t['nodes_per_s'] if t['nodes_per_s'] else 0:.3f}")
        if args.profile:
            profile(paths, store, args.budget)
    return 0


if __name__ == "__main__":
    sys.exit(main())
