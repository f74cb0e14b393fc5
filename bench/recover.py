"""Recovery planning beside Fast Downward lama-first, in the same run.

    python bench/recover.py                 # the situations of kb/situations
    python bench/recover.py --campaign      # the generated campaign
    python bench/recover.py --campaign --limit 20 --fd-timeout 60
    python bench/recover.py --campaign --only "^dfs_"   # one plan's situations
    python bench/recover.py --campaign --mixed 3 --seed 7 --only "^mix"   # held-out plans

One episode is learned from the paper's training case (Figs. 4-5). Every
situation then runs three ways, each as a whole process (start-up, kb load,
grounding, search), one after the other on this machine:
  * guided   -- `recall recover SITUATION --json` with that episode
                (skeleton-guided, complete fallback when it does not fit);
  * fallback -- `recall recover SITUATION --json --unguided` (the complete
                search alone);
  * lama     -- Fast Downward --alias lama-first on `recall pddl --situation`
                (translate + search), if up-fast-downward is installed; its
                plan is checked against recall's recovery goal too.

The campaign (--campaign) generates the situations systematically, along
recall's nominal plan, lama-first's nominal plan and the paper's depth-first
plan (valid plans of other lengths and orders; the depth-first one leaves
spares on the table) -- and, with --mixed N, N more: recall's plan with
its assemblies reordered at random (--seed), each order checked by the
validator, so that the failures come in orders no one tuned for: every
assemble operation x every already-assembled
component in contact with the component being assembled, diagnosed
defective_assembly; then, per assemble operation, two and three contacting
components defective at once (the others found at the same inspection:
failure_observation/3); a contact defective and the first component
assembled too (a deep defect: nearly everything comes off); the part being
assembled itself defective (defective_part), which needs a spare -- where
none is left (a single lever, say), no recovery exists and recall must say
so at once; that part and its first spare defective (a spare short); and two
defective pegs, which leaves fewer usable pegs than the product needs.

lama-first plans on `recall pddl --situation`, whose goal is recall's
recovery goal written out; its plan is replayed by recall's validator and
goal. Solvable means some plan reaches that goal.

The table has one row per situation; the summary gives solved / solvable,
the median and worst whole-process wall ratio recall / lama-first, the
plans longer than lama-first's, nodes per second of recall's search, and the
peak memory of any recall process. The machine may be shared: the ratios
are what to read.
"""
from __future__ import annotations

import argparse
import json
import os
import random
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.plan import fd_script  # noqa: E402
from recall.kb.episodes.service import episode_engine, learn_and_store, situation_from_file  # noqa: E402
from recall.kb.episodes.situations import RecoveryGoal, write_recovery_pddl  # noqa: E402
from recall.kb.episodes.store import EpisodeStore  # noqa: E402
from recall.kb.planning.pddl import plan_from_pddl, write_pddl  # noqa: E402
from recall.kb.planning.planner import domain_for, plan_problem, validate  # noqa: E402
from recall.lang import read_term, writeq  # noqa: E402
from recall.lang.terms import Struct, to_list  # noqa: E402

TRAINING = ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"
SITUATIONS = ROOT / "kb" / "situations"


# ---------------------------------------------------------------------------
# running the three
def run_recall(path: Path, store: Path, guided: bool, budget: int, timeout: float) -> dict:
    cmd = [sys.executable, "-m", "recall", "recover", str(path), "--json", "--store", str(store),
           "--budget", str(budget)] + ([] if guided else ["--unguided"])
    # /usr/bin/time measures the peak memory of recall itself (a child forked
    # from this big process would report this one's size)
    timer = shutil.which("time", path="/usr/bin")
    rss_file = tempfile.NamedTemporaryFile(suffix=".rss", delete=False)
    rss_file.close()
    if timer:
        cmd = [timer, "-f", "%M", "-o", rss_file.name, *cmd]
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        t0 = time.perf_counter()
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True, cwd=tempfile.gettempdir(), env=child_env())
        deadline = t0 + timeout
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() > deadline:
                proc.kill()
                proc.wait()
                return {"wall": timeout, "error": "timeout"}
            time.sleep(0.005)
        wall = time.perf_counter() - t0
        code = os.waitstatus_to_exitcode(status)
        try:
            rss = int(Path(rss_file.name).read_text().split()[-1]) / 1024 if timer else usage.ru_maxrss / 1024
        except (OSError, ValueError, IndexError):
            rss = 0.0
        os.unlink(rss_file.name)
        out.seek(0)
        err.seek(0)
        text, errors = out.read(), err.read()
    try:
        data = json.loads(text)
    except json.JSONDecodeError:
        return {"wall": wall, "error": (errors.strip().splitlines() or ["?"])[-1][:120], "code": code,
                "rss": rss}
    data["wall"] = wall
    data["code"] = code
    data["rss"] = rss                             # MB: this recall process's peak
    return data


def run_fd(args: list[str], cwd: str, timeout: float) -> bool:
    """Fast Downward in a process group of its own, killed whole at the timeout
    (the driver's search child would outlive a plain kill). False on timeout."""
    proc = subprocess.Popen([sys.executable, *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True, env=child_env())
    try:
        proc.wait(timeout=timeout)
        return True
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
        return False


def child_env() -> dict:
    """The environment of the measured processes: bytecode caching on, as in
    an installed package (a PYTHONDONTWRITEBYTECODE shell makes every Python
    program recompile its modules each run: recall and FD's translator alike)."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def run_lama(engine, situation, fd: Path, timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        dom, prob = write_recovery_pddl(engine, situation, tmp)
        t0 = time.perf_counter()
        if not run_fd([str(fd), "--alias", "lama-first", str(dom), str(prob)], tmp, timeout):
            return {"wall": timeout, "plan": None, "timeout": True}
        wall = time.perf_counter() - t0
        plan_file = Path(tmp) / "sas_plan"
        if not plan_file.exists():
            return {"wall": wall, "plan": None}
        return {"wall": wall, "plan": plan_from_pddl(plan_file.read_text().splitlines())}


def accepted(domain, situation, plan: list[str]) -> bool:
    plan = [_quote(p) for p in plan]
    check = validate(domain, situation.failure, plan)
    return bool(check) and RecoveryGoal.of(domain, situation).reached(check.final_state)


def _quote(op: str) -> str:
    """PDDL drops the quotes of names like obj_#1; put them back."""
    name, _, rest = op.partition("(")
    args = rest.rstrip(")").split(",") if rest else []
    args = [f"'{a}'" if "#" in a and not a.startswith("'") else a for a in args]
    return f"{name}({','.join(args)})" if args else name


# ---------------------------------------------------------------------------
# the campaign
def nominal_plans(engine, fd: Path | None, timeout: float, mixed: int = 0,
                  seed: int = 0) -> list[tuple[str, list[str]]]:
    """recall's optimal plan, lama-first's and the depth-first plan of the
    nominal problem, and `mixed` reorderings of recall's plan."""
    plans = [("recall", plan_problem("cranfield", engine=engine).plan)]
    if fd is not None:
        with tempfile.TemporaryDirectory() as tmp:
            dom, prob = write_pddl(engine, "cranfield", tmp)
            run_fd([str(fd), "--alias", "lama-first", str(dom), str(prob)], tmp, timeout)
            plan_file = Path(tmp) / "sas_plan"
            if plan_file.exists():
                plan = plan_from_pddl(plan_file.read_text().splitlines())
                if validate(domain_for(engine), "cranfield", plan).ok:
                    plans.append(("lama", plan))
    # the paper's depth-first strategy: a third order of assembly, when it differs
    dfs = plan_problem("cranfield", engine=engine, strategy="dfs").plan
    if dfs and all(dfs != p for _, p in plans) and validate(domain_for(engine), "cranfield", dfs).ok:
        plans.append(("dfs", dfs))
    rng = random.Random(seed)
    for j in range(mixed):
        plan = mixed_plan(domain_for(engine), plans[0][1], rng)
        if all(plan != p for _, p in plans):
            plans.append((f"mix{seed}x{j}", plan))
    return plans


def mixed_plan(domain, plan: list[str], rng: random.Random, swaps: int = 300) -> list[str]:
    """The plan cut after each assembly into runs (the logistics that lead
    to an assembly, and the assembly), with random neighbouring runs
    swapped wherever the plan stays valid: another order of assembly, its
    tool and pallet changes where the new order puts them."""
    runs: list[list[str]] = [[]]
    for text in plan:
        runs[-1].append(text)
        if text.startswith("assemble("):
            runs.append([])
    if not runs[-1]:
        runs.pop()
    for _ in range(swaps):
        i = rng.randrange(len(runs) - 1)
        candidate = runs[:i] + [runs[i + 1], runs[i]] + runs[i + 2:]
        if validate(domain, "cranfield", [t for run in candidate for t in run]).ok:
            runs = candidate
    return [t for run in runs for t in run]


def _term(engine, text: str):
    return read_term(text, ops=engine.ops, flags=engine.flags)[0]


def generate(engine, outdir: Path, plans: list[tuple[str, list[str]]]) -> list[tuple[str, Path]]:
    """Situation files for every failure the campaign covers."""
    domain = domain_for(engine)
    contacts = {writeq(s["C"]): [writeq(x) for x in to_list(s["L"])]
                for s in engine.solve_text("component_contacts(C, L)")}
    out: list[tuple[str, Path]] = []

    def write(kind: str, sid: str, diag: str, op: str, before: list[str], observed: list[str] = ()) -> None:
        lines = [f"failure_situation({sid}, cranfield, {diag}, {op}).",
                 f"plan_before_failure({sid}, cranfield, [{', '.join(before)}])."]
        if observed:
            lines.append(f"failure_observation({sid}, [], [{', '.join(observed)}]).")
        path = outdir / f"{sid}.kb"
        path.write_text("\n".join(lines) + "\n")
        out.append((kind, path))

    for plan_name, plan in plans:
        state, _ = domain.state([]), None
        from recall.kb.planning.planner import problem_of
        state, _goal = problem_of(engine, domain, "cranfield")
        for i, text in enumerate(plan):
            op = _term(engine, text)
            check, step = domain.check_step(state, op)
            if op.name == "assemble":
                comp, prod, fix = writeq(op.args[3]), writeq(op.args[5]), writeq(op.args[6])
                rep = {writeq(f.args[0]): writeq(f.args[1]) for f in state.facts
                       if type(f) is Struct and f.name == "represented_by"}
                order = [writeq(_term(engine, t).args[3]) for t in plan[:i] if t.startswith("assemble(")]
                done = [c for c in contacts.get(comp, []) if c in rep]
                for x in done:
                    write("defective", f"{plan_name}_{i:02d}_{comp}_{x}",
                          f"defective_assembly({rep[x]}, {x}, {prod}, {fix})", text, plan[:i])
                if len(done) >= 2:
                    x, y = done[-1], done[-2]
                    write("two defective", f"{plan_name}_{i:02d}_{comp}_{x}_{y}",
                          f"defective_assembly({rep[x]}, {x}, {prod}, {fix})", text, plan[:i],
                          [f"defective({rep[y]})"])
                if len(done) >= 3:
                    x, y, z = done[-1], done[-2], done[-3]
                    write("three defective", f"{plan_name}_{i:02d}_{comp}_{x}_{y}_{z}",
                          f"defective_assembly({rep[x]}, {x}, {prod}, {fix})", text, plan[:i],
                          [f"defective({rep[y]})", f"defective({rep[z]})"])
                # a contact defective, and the first component assembled too (found at the
                # same inspection): nearly everything comes off
                base = next((c for c in order if c not in done and c != comp), None)
                if done and base is not None:
                    x = done[-1]
                    write("deep defect", f"{plan_name}_{i:02d}_{comp}_{x}_deep_{base}",
                          f"defective_assembly({rep[x]}, {x}, {prod}, {fix})", text, plan[:i],
                          [f"defective({rep[base]})"])
                write("defective part", f"{plan_name}_{i:02d}_{comp}_part",
                      f"defective_part({writeq(op.args[2])})", text, plan[:i])
                # the part defective and its first spare too: the next spare, a feeder, or no recovery
                part = writeq(op.args[4])
                spare = _spares(state, part, exclude=writeq(op.args[2]))
                if spare:
                    write("spare short", f"{plan_name}_{i:02d}_{comp}_spare",
                          f"defective_part({writeq(op.args[2])})", text, plan[:i], [f"defective({spare[0]})"])
                pegs = [c for c in rep if writeq(_part(engine, c)) == "spacer_peg"]
                if len(pegs) >= 2 and comp not in pegs and plan_name == plans[0][0]:
                    write("two pegs", f"{plan_name}_{i:02d}_{comp}_pegs",
                          f"defective_assembly({rep[pegs[0]]}, {pegs[0]}, {prod}, {fix})", text, plan[:i],
                          [f"defective({rep[pegs[1]]})"] + [f"defective({o})" for o in _spares(state, "spacer_peg")])
            state = domain.apply(state, step)
    return out


def _part(engine, comp: str):
    sol = engine.once_text(f"mate(_, {comp}, P, _, _, _)")
    return sol["P"] if sol else None


def _spares(state, part: str, exclude: str = "") -> list[str]:
    typed = {writeq(f.args[0]) for f in state.facts if type(f) is Struct and f.name == "object_type"
             and writeq(f.args[1]) == part}
    return sorted(writeq(f.args[0]) for f in state.facts if type(f) is Struct and f.name == "part_in_pallet"
                  and writeq(f.args[0]) in typed and writeq(f.args[0]) != exclude)[:1]


# ---------------------------------------------------------------------------
def fmt(x, nd=2) -> str:
    return "-" if x is None else (f"{x:.{nd}f}" if isinstance(x, float) else str(x))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--campaign", action="store_true", help="the generated campaign (else kb/situations)")
    ap.add_argument("--limit", type=int, default=0, help="at most N situations (0: all)")
    ap.add_argument("--budget", type=int, default=20_000, help="recall's node budget")
    ap.add_argument("--timeout", type=float, default=120.0, help="seconds for each recall run")
    ap.add_argument("--fd-timeout", type=float, default=120.0, help="seconds for each Fast Downward run")
    ap.add_argument("--keep", metavar="DIR", help="write the generated situations to DIR")
    ap.add_argument("--only", metavar="REGEX", help="the situations whose name matches REGEX")
    ap.add_argument("--mixed", type=int, default=0, metavar="N",
                    help="with --campaign: N more nominal plans, recall's reordered at random")
    ap.add_argument("--seed", type=int, default=0, help="the seed of the --mixed reorderings")
    ap.add_argument("--generate-only", action="store_true",
                    help="with --campaign --keep DIR: write the situations (for bench/learning.py DIR) and stop")
    args = ap.parse_args()
    if args.generate_only and not (args.campaign and args.keep):
        ap.error("--generate-only needs --campaign and --keep DIR")
    found = fd_script()
    fd = Path(found) if found else None
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="recall_campaign_"))
    work.mkdir(parents=True, exist_ok=True)
    store_path = work / "episodes.sqlite"
    if store_path.exists():
        store_path.unlink()
    _, domain, training = situation_from_file(str(TRAINING))
    with EpisodeStore(store_path) as store:
        learn_and_store(domain, training, store)
    if args.campaign:
        engine = episode_engine()
        plans = nominal_plans(engine, fd, args.fd_timeout, args.mixed, args.seed)
        print("nominal plans: " + ", ".join(f"{n} ({len(p)} operations)" for n, p in plans))
        cases = generate(engine, work, plans)
        if args.generate_only:
            print(f"{len(cases)} situations written to {work}")
            return 0
    else:
        cases = [("given", p) for p in sorted(SITUATIONS.glob("*.kb"))]
    if args.only:
        cases = [(k, p) for k, p in cases if re.search(args.only, p.stem)]
    if args.limit:
        cases = cases[:args.limit]
    print(f"{len(cases)} situations; recall budget {args.budget} nodes; FD "
          f"{'lama-first' if fd else 'not installed (pip install up-fast-downward)'}\n")
    header = (f"{'situation':<34}{'kind':<15}{'guided':>7}{'by':>9}{'s':>6}   {'fallbk':>6}{'s':>6}"
              f"   {'lama':>5}{'s':>6}{'ok':>4}   {'ratio':>6}")
    print(header)
    print("-" * len(header))
    rows = []
    for kind, path in cases:
        g = run_recall(path, store_path, True, args.budget, args.timeout)
        u = run_recall(path, store_path, False, args.budget, args.timeout)
        if g.get("code") == 3:
            # no stored episode for this failure (the paper would ask for a
            # demonstration): the complete search is what recall runs
            g = dict(u, no_episode=True)
        lama = {"wall": None, "plan": None}
        lama_ok = None
        if fd is not None:
            engine, dom, s = situation_from_file(str(path))
            lama = run_lama(engine, s, fd, args.fd_timeout)
            lama_ok = bool(lama["plan"]) and accepted(dom, s, lama["plan"])
        row = {"name": path.stem, "kind": kind, "g": g, "u": u, "lama": lama, "lama_ok": lama_ok}
        rows.append(row)
        ratio = g["wall"] / lama["wall"] if lama.get("wall") else None
        row["ratio"] = ratio

        def cell(r):
            if r.get("unsolvable"):
                return "none"
            return str(r["length"]) if r.get("valid") else ("fail" if "error" not in r else "err")
        lama_len = str(len(lama["plan"])) if lama.get("plan") is not None else "-"
        print(f"{path.stem[:33]:<34}{kind:<15}{cell(g):>7}{(g.get('solved_by') or '-'):>9}{g['wall']:>6.2f}   "
              f"{cell(u):>6}{u['wall']:>6.2f}   {lama_len:>5}{fmt(lama.get('wall')):>6}"
              f"{('yes' if lama_ok else 'no') if lama_ok is not None else '':>4}   {fmt(ratio):>6}", flush=True)
    summary(rows)
    print(f"\nsituations in {work}")
    return 0


def summary(rows: list[dict]) -> None:
    # solvable: a plan reaches recall's recovery goal (recall's, or lama-first's
    # checked by recall's validator and goal: the PDDL goal is the same goal)
    solvable = [r for r in rows if r["lama_ok"] or r["g"].get("valid") or r["u"].get("valid")]
    unsolvable = [r for r in rows if r not in solvable]
    weaker = [r for r in rows if r["lama"].get("plan") and not r["lama_ok"]]
    solved = [r for r in solvable if r["g"].get("valid")]
    solved_u = [r for r in solvable if r["u"].get("valid")]
    said_none = [r for r in unsolvable if r["g"].get("unsolvable")]
    wrong_none = [r for r in solvable if r["g"].get("unsolvable")]
    ratios = [r["ratio"] for r in solvable if r["ratio"] is not None and r["lama_ok"]]
    ratios_u = [r["u"]["wall"] / r["lama"]["wall"] for r in solvable if r["lama_ok"]]
    optimal = [r for r in solved if r["g"].get("optimal")]
    longer = [r for r in solved if r["lama_ok"] and r["g"]["length"] > len(r["lama"]["plan"])]
    shorter = [r for r in solved if r["lama_ok"] and r["g"]["length"] < len(r["lama"]["plan"])]
    by = {k: sum(1 for r in solved if r["g"].get("solved_by") == k) for k in ("skeleton", "fallback")}
    nodes = sum(r["g"].get("expanded", 0) for r in rows)
    secs = sum(r["g"].get("search_seconds", 0) for r in rows)
    none_walls = [r["g"]["wall"] for r in said_none]
    fd_none = [r for r in unsolvable if r["lama"].get("timeout")]
    peak = max([r["g"].get("rss", 0) for r in rows] + [r["u"].get("rss", 0) for r in rows])
    print("\nsummary")
    print(f"  solved (guided)        {len(solved)} / {len(solvable)} solvable  "
          f"(skeleton {by['skeleton']}, fallback {by['fallback']})")
    print(f"  solved (fallback only) {len(solved_u)} / {len(solvable)}")
    print(f"  proved optimal         {len(optimal)} / {len(solved)} guided plans")
    print(f"  no recovery exists     {len(said_none)} / {len(unsolvable)} reported as such"
          + (f", slowest {max(none_walls):.2f} s whole process" if none_walls else "")
          + (f"; WRONGLY for {len(wrong_none)} solvable" if wrong_none else "")
          + (f"; lama-first ran into its time limit on {len(fd_none)}" if fd_none else ""))
    if ratios:
        print(f"  wall / lama-first      (solvable, both solved) guided median {statistics.median(ratios):.2f}x, worst {max(ratios):.2f}x; "
              f"fallback median {statistics.median(ratios_u):.2f}x, worst {max(ratios_u):.2f}x")
        print(f"  plans vs lama-first    {len(longer)} longer, {len(shorter)} shorter, "
              f"{len(solved) - len(longer) - len(shorter)} as long; lama-first's plans accepted by recall's goal: "
              f"{sum(1 for r in rows if r['lama_ok'])} / {sum(1 for r in rows if r['lama'].get('plan'))}")
    if weaker:
        print(f"  lama-first rejected    {len(weaker)} plans fail recall's validator or goal "
              f"({', '.join(r['name'] for r in weaker[:6])}{', ...' if len(weaker) > 6 else ''}); "
              f"the ratios leave them out")
    print(f"  recall search          {nodes} nodes in {secs:.2f} s: {nodes / secs if secs else 0:,.0f} nodes/s "
          f"(guided, search only)")
    print(f"  peak memory            {peak:.0f} MB (the largest recall process)")
    print(f"  machine                {os.cpu_count()} cores, shared: read the ratios")


if __name__ == "__main__":
    sys.exit(main())
