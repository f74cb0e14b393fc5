"""Recovery planning: skeleton-guided vs unguided vs Fast Downward lama-first.

Run: python bench/recover.py [--budget N] [--only NAME]

One episode is learned from the paper's training case (Figs. 4-5); then for
the training case and each situation of kb/situations, in this run:
  * guided   -- recall's skeleton-guided search with that episode;
  * unguided -- the same domain, A* with the nominal cost_estimate and no
                skeleton, stopped after --budget expanded nodes;
  * lama     -- Fast Downward --alias lama-first on `recall pddl --situation`
                (the whole run: translate + search), if up-fast-downward is
                installed. Its plan is checked against recall's recovery goal
                too ("accepted"), which is stricter than the PDDL goal: it wants
                the parts that were taken off put back, not fresh ones.
Targets (issue 4): guided well under a second, faster than lama-first's run,
at least 100x fewer nodes than unguided, plans no longer than lama-first's.
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.plan import fd_script  # noqa: E402
from recall.kb.episode_service import learn_and_store, recover_situation, situation_from_file  # noqa: E402
from recall.kb.memory import EpisodeStore  # noqa: E402
from recall.kb.pddl import plan_from_pddl, write_recovery_pddl  # noqa: E402
from recall.kb.planner import validate  # noqa: E402
from recall.kb.situations import RecoveryGoal  # noqa: E402

TRAINING = ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"
SITUATIONS = ROOT / "kb" / "situations"


def run_lama(engine, situation, fd: Path, timeout: float) -> tuple[float, list[str] | None]:
    with tempfile.TemporaryDirectory() as tmp:
        dom, prob = write_recovery_pddl(engine, situation, tmp)
        t0 = time.perf_counter()
        try:
            subprocess.run([sys.executable, str(fd), "--alias", "lama-first", str(dom), str(prob)],
                           cwd=tmp, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return timeout, None
        wall = time.perf_counter() - t0
        plan_file = Path(tmp) / "sas_plan"
        if not plan_file.exists():
            return wall, None
        return wall, plan_from_pddl(plan_file.read_text().splitlines())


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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--budget", type=int, default=10_000, help="unguided node budget (default 10000)")
    ap.add_argument("--fd-timeout", type=float, default=120.0, help="seconds for each Fast Downward run")
    ap.add_argument("--only", help="run one situation (file stem)")
    args = ap.parse_args()
    found = fd_script()
    fd = Path(found) if found else None
    store_path = Path(tempfile.mkdtemp()) / "episodes.sqlite"
    _, domain, training = situation_from_file(str(TRAINING))
    with EpisodeStore(store_path) as store:
        t0 = time.perf_counter()
        learn_and_store(domain, training, store)
        print(f"learned the training episode in {time.perf_counter() - t0:.2f} s\n")
        paths = [TRAINING] + sorted(p for p in SITUATIONS.glob("*.kb") if p != TRAINING)
        if args.only:
            paths = [p for p in paths if p.stem == args.only]
        header = (f"{'situation':<22}{'guided':>8}{'nodes':>7}{'s':>7}   {'unguided':>9}{'nodes':>7}{'s':>7}"
                  f"   {'lama':>5}{'s':>7}{'ok':>4}   {'nodes ratio':>11}{'time vs lama':>13}")
        print(header)
        print("-" * len(header))
        for path in paths:
            engine, dom, s = situation_from_file(str(path))
            g, _ = recover_situation(engine, dom, s, store)
            g_ok = g.solved and bool(validate(dom, s.failure, g.plan))
            engine2, dom2, s2 = situation_from_file(str(path))
            u, _ = recover_situation(engine2, dom2, s2, store, guided=False, budget=args.budget)
            if fd is not None:
                lama_s, lama_plan = run_lama(engine, s, fd, args.fd_timeout)
                lama_len = str(len(lama_plan)) if lama_plan is not None else "-"
                lama_ok = "yes" if lama_plan and accepted(dom, s, lama_plan) else "no"
                vs = f"{lama_s / g.seconds:.1f}x" if g.seconds else "-"
            else:
                lama_s, lama_len, lama_ok, vs = float("nan"), "n/a", "", "-"
            g_len = str(g.length) if g_ok else "fail"
            u_len = str(u.length) if u.solved else "none"
            ratio = (f"{u.expanded / g.expanded:.0f}x" if u.solved else f">{u.expanded / g.expanded:.0f}x") \
                if g.expanded else "-"
            print(f"{path.stem:<22}{g_len:>8}{g.expanded:>7}{g.seconds:>7.2f}   {u_len:>9}{u.expanded:>7}"
                  f"{u.seconds:>7.1f}   {lama_len:>5}{lama_s:>7.2f}{lama_ok:>4}   {ratio:>11}{vs:>13}")
    if fd is None:
        print("\nFast Downward not found: pip install up-fast-downward to compare with lama-first")
    print("\nunguided: 'none' = no plan within the budget; nodes ratio = unguided / guided expanded nodes"
          "\ntime vs lama = lama-first's whole run / guided search time (above 1x: guided is faster)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
