"""What the episodes buy: the recovery searches guided by a stored episode
against the same search unguided, under each heuristic.

    python bench/learning.py                         # kb/situations, the training episode
    python bench/learning.py DIR --limit 40          # a kept campaign (bench/recover.py --campaign --keep DIR)
    python bench/learning.py DIR --heuristics blind kb --only '^recall_'

For every situation and heuristic (kb, ff, blind by default) up to four
runs in this one process, each as `recall recover S.kb --heuristic H` runs
them (`--runs` picks the guided ones): `paper` and `f`, the lookup (the
skeleton instantiated without a search) and then the guided search in that
node order; `search`, the f-order guided search without the lookup; and
`unguided`, the complete search alone, always run. Printed per run: solved
within the budget (L: by the lookup), nodes expanded (states visited, for a
lookup), search seconds, plan length. Then a summary per heuristic: solved
counts; over the situations where the skeleton fits (a guided run solved it
from the skeleton), per guided run, how many the lookup solved and the
median ratios to the unguided search of nodes, search and whole time (where
both solved), the plans longer than the unguided search's; and where it
does not fit, the worst and median whole-time ratio. Every plan is
validated against the situation's recovery goal; an invalid one is counted
unsolved and flagged. The machine may be shared: read the ratios.
"""
from __future__ import annotations

import argparse
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from recall.kb.episodes.service import learn_and_store, recover_situation, situation_from_file  # noqa: E402
from recall.kb.episodes.situations import RecoveryGoal  # noqa: E402
from recall.kb.episodes.store import EpisodeStore  # noqa: E402

TRAINING = ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"
# (label, order, guided, lookup): the lookup first (the default), then the
# guided search in either order; the guided f-order search without the
# lookup (what the skeleton bought before it); the complete search alone
RUNS = (("paper", "paper", True, True), ("f", "f", True, True), ("search", "f", True, False),
        ("unguided", "f", False, False))


def run_one(path: Path, store: EpisodeStore, heuristic: str, order: str, guided: bool, lookup: bool,
            budget: int) -> dict:
    t0 = time.perf_counter()
    engine, domain, situation = situation_from_file(str(path))
    r, _ = recover_situation(engine, domain, situation, store, guided=guided, budget=budget, order=order,
                             heuristic=heuristic, lookup=lookup)
    run = domain.replay(situation.failure, [s.op for s in r.steps])
    valid = r.solved and run.ok and RecoveryGoal.of(domain, situation).reached(run.state)
    return {"solved": valid, "invalid": r.solved and not valid, "unsolvable": r.unsolvable, "by": r.solved_by,
            "reuse": r.reuse,
            "expanded": r.expanded, "search": r.search_seconds, "whole": time.perf_counter() - t0,
            "length": r.length if valid else None}


def ratio(a: float, b: float) -> float | None:
    return a / b if b else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", nargs="?", default=str(ROOT / "kb" / "situations"),
                    help="situation files (default kb/situations)")
    ap.add_argument("--store", help="the episode store (default DIR/episodes.sqlite if there, else the training "
                                    "case's episode learned afresh)")
    ap.add_argument("--heuristics", nargs="+", default=["kb", "ff", "blind"], choices=["kb", "ff", "add", "blind"])
    ap.add_argument("--only", help="situations whose name matches REGEX")
    ap.add_argument("--limit", type=int, help="the first N situations")
    ap.add_argument("--budget", type=int, default=20_000)
    ap.add_argument("--sample", type=int, help="N situations spread evenly over the sorted list")
    ap.add_argument("--runs", nargs="+", choices=[label for label, *_ in RUNS[:-1]],
                    default=[label for label, *_ in RUNS[:-1]], help="the guided runs (the unguided one always runs)")
    args = ap.parse_args(argv)
    folder = Path(args.dir)
    paths = sorted(folder.glob("*.kb"))
    if args.only:
        paths = [p for p in paths if re.search(args.only, p.stem)]
    if args.limit:
        paths = paths[:args.limit]
    if args.sample and args.sample < len(paths):
        paths = [paths[i * len(paths) // args.sample] for i in range(args.sample)]
    chosen = [r for r in RUNS if r[0] in args.runs] + [RUNS[-1]]
    store_path = Path(args.store) if args.store else folder / "episodes.sqlite"
    if not store_path.exists():
        store_path = Path(tempfile.mkdtemp(prefix="recall_learning_")) / "episodes.sqlite"
        _, domain, training = situation_from_file(str(TRAINING))
        with EpisodeStore(store_path) as store:
            learn_and_store(domain, training, store)
    print(f"{len(paths)} situations, store {store_path}, budget {args.budget} nodes\n")
    rows: dict[str, list[tuple]] = {h: [] for h in args.heuristics}
    print(f"{'':<37}" + "   ".join(f"{label:<26}" for label, *_ in chosen))
    with EpisodeStore(store_path, readonly=True) as store:     # read only: a committed store stays as it is
        for path in paths:
            for h in args.heuristics:
                runs = [run_one(path, store, h, order, guided, lookup, args.budget)
                        for _, order, guided, lookup in chosen]
                rows[h].append((path.stem, *runs))
                cells = [f"{'ok' if r['solved'] else ('none' if r['unsolvable'] else '--')}"
                         f"{'!' if r['invalid'] else ''}{'L' if r['reuse'] == 'lookup' else ' '}"
                         f"{r['expanded']:>6} {r['search']:6.3f}s {r['length'] or '-':>3}"
                         for r in runs]
                print(f"{path.stem[:30]:<31}{h:<6}" + "   ".join(f"{c:<26}" for c in cells), flush=True)
    summarize(rows, [label for label, *_ in chosen])
    invalid = sum(r[i]["invalid"] for rs in rows.values() for r in rs for i in range(1, len(chosen) + 1))
    print(f"\ninvalid plans: {invalid}")
    return 1 if invalid else 0


def summarize(rows: dict[str, list[tuple]], labels: list[str]) -> None:
    """Per heuristic: solved counts; where the skeleton fits (a guided run
    solved it from the skeleton), each guided run's median ratios to the
    unguided search; where it does not, the default run's worst whole-time
    ratio; plans longer than the unguided search's."""
    med = lambda xs: f"{statistics.median(xs):.3f}" if xs else "-"
    last = len(labels)                    # the unguided run's column in a row
    for h, rs in rows.items():
        solvable = [r for r in rs if not r[last]["unsolvable"]]
        fits = [r for r in solvable if any(r[i]["by"] == "skeleton" for i in range(1, last))]
        print(f"\n{h}: {len(solvable)} solvable, the skeleton fits {len(fits)}; solved "
              + ", ".join(f"{label} {sum(r[i + 1]['solved'] for r in solvable)}" for i, label in enumerate(labels)))
        for i, label in enumerate(labels[:-1], start=1):
            both = [r for r in fits if r[i]["solved"] and r[last]["solved"]]
            nodes = [x for x in (ratio(r[i]["expanded"], r[last]["expanded"]) for r in both) if x is not None]
            search = [x for x in (ratio(r[i]["search"], r[last]["search"]) for r in both) if x is not None]
            whole = [x for x in (ratio(r[i]["whole"], r[last]["whole"]) for r in both) if x is not None]
            looked = sum(r[i]["reuse"] == "lookup" for r in fits)
            longer = sum(1 for r in both if r[i]["length"] > r[last]["length"])
            misses = [x for x in (ratio(r[i]["whole"], r[last]["whole"]) for r in solvable
                                  if r not in fits and r[last]["solved"]) if x is not None]
            print(f"  {label:<9} where it fits ({len(both)} both solved): by lookup {looked}, median ratio to "
                  f"unguided: nodes {med(nodes)}, search {med(search)}, whole {med(whole)}; plans longer {longer}; "
                  f"where it does not fit ({len(misses)}): worst whole {max(misses) if misses else '-':}"
                  f"{'' if not misses else f', median {statistics.median(misses):.3f}'}")


if __name__ == "__main__":
    sys.exit(main())
