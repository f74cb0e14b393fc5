"""Where one node of the recovery search goes: its parts, each timed alone.

    python bench/search_floor.py DIR                 # every DIR/*.kb
    python bench/search_floor.py DIR --only peg --limit 40

For each situation the complete search (A* with the recovery estimate, as
`recall recover --unguided` runs its first round) is run once, recording
the states it expanded, the states it estimated and the states it tested
for the goal. Each part is then run again alone on exactly those states,
on a freshly loaded problem (so no memo is warmer than it was in the
search): successor generation, the canonical signatures of the children,
the estimate, the goal test. What is left of the search's own time is the
loop itself (the open list, the duplicate table, the node records).

The figures are microseconds per expansion, summed over the situations.
20,000 nodes per second (issue 10's target) is 50 us per expansion for
everything; the table shows which parts alone already spend that budget.
Fast Downward's own search speed on the same problems is measured by
`bench/search_speed.py DIR --fd`.
"""
from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from recall.kb.episodes.recovery import RecoveryProblem  # noqa: E402
from recall.kb.episodes.service import situation_from_file  # noqa: E402
from recall.kb.episodes.situations import goal_of  # noqa: E402
from recall.kb.planning.search import best_first, gc_paused  # noqa: E402

BUDGET_US = 1e6 / 20_000


def problem_of(path: Path) -> RecoveryProblem:
    _, domain, situation = situation_from_file(str(path))
    return RecoveryProblem(domain, situation.failure, situation.expected, goal_of(situation, domain))


def record(path: Path, budget: int) -> tuple[float, int, list, list, list] | None:
    """The search's time and expansions, and the states (as fact sets) it
    expanded, estimated and goal-tested; None when there is nothing to search."""
    problem = problem_of(path)
    task = problem.task
    if problem.estimate(problem.start) is None or problem.reached(problem.start):
        return None
    # the timed run is the plain one; a second, recording run on a fresh
    # problem sees the same states (the search is deterministic)
    t0 = time.perf_counter()
    result = best_first(task, problem.start, problem.reached, problem.estimate, max_expansions=budget)
    seconds = time.perf_counter() - t0
    expanded: list[int] = []
    estimated: list[int] = []
    tested: list[int] = []
    problem = problem_of(path)
    task = problem.task
    successors, estimate, reached = task.successors, problem.estimate, problem.reached
    task.successors = lambda bits: (expanded.append(bits), successors(bits))[1]
    best_first(task, problem.start, lambda b: (tested.append(b), reached(b))[1],
               lambda b: (estimated.append(b), estimate(b))[1], max_expansions=budget)
    as_facts = task.state
    return (seconds, result.expanded, [as_facts(b) for b in expanded], [as_facts(b) for b in estimated],
            [as_facts(b) for b in tested])


def alone(path: Path, states: list, each) -> float:
    """Seconds of `each(problem, bits)` over the states, on a fresh problem."""
    problem = problem_of(path)
    bits = [problem.task.bits(s) for s in states]
    with gc_paused():
        t0 = time.perf_counter()
        for b in bits:
            each(problem, b)
        return time.perf_counter() - t0


def _signatures(problem: RecoveryProblem, bits: int) -> None:
    task = problem.task
    task.signature(bits)
    for k, child in task.successors(bits):
        task.child_signature(bits, k, child)


def replay(path: Path, expanded: list, estimated: list, tested: list) -> dict[str, float]:
    """Seconds of each part alone on the recorded states."""
    successors = alone(path, expanded, lambda problem, b: problem.task.successors(b))
    return {"successors": successors,
            "signatures": alone(path, expanded, _signatures) - successors,
            "estimate": alone(path, estimated, lambda problem, b: problem.estimate(b)),
            "goal test": alone(path, tested, lambda problem, b: problem.reached(b))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", type=Path, help="the situation files (bench/recover.py --campaign --keep DIR)")
    ap.add_argument("--only", metavar="REGEX", help="only situations whose name matches")
    ap.add_argument("--limit", type=int, metavar="N", help="at most N situations")
    ap.add_argument("--budget", type=int, default=20_000, metavar="N", help="expansions per search (default 20000)")
    args = ap.parse_args()
    paths = sorted(p for p in args.dir.glob("*.kb") if not args.only or re.search(args.only, p.stem))
    paths = paths[:args.limit] if args.limit else paths
    if not paths:
        print(f"search_floor: no situation files in {args.dir}", file=sys.stderr)
        return 2
    search = nodes = 0.0
    parts: dict[str, float] = {}
    counts = {"estimated": 0, "tested": 0, "generated": 0}
    for i, path in enumerate(paths, 1):
        print(f"\r{i}/{len(paths)} {path.stem[:40]:<40}", end="", file=sys.stderr, flush=True)
        rec = record(path, args.budget)
        if rec is None:
            continue
        seconds, expanded, states, estimated, tested = rec
        search += seconds
        nodes += expanded
        counts["estimated"] += len(estimated)
        counts["tested"] += len(tested)
        for name, t in replay(path, states, estimated, tested).items():
            parts[name] = parts.get(name, 0.0) + t
    print(file=sys.stderr)
    if not nodes:
        print("search_floor: no situation needed a search", file=sys.stderr)
        return 1
    per = 1e6 / nodes
    print(f"{len(paths)} situations, {nodes:,.0f} expansions, A* {search:.2f} s: "
          f"{nodes / search:,.0f} nodes/s, {search * per:.1f} us per expansion (target {BUDGET_US:.0f} us)")
    print(f"per expansion: {counts['estimated'] / nodes:.2f} states estimated, "
          f"{counts['tested'] / nodes:.2f} goal tests")
    print(f"{'part':<14}{'us/expansion':>14}{'share':>8}{'alone: nodes/s':>16}")
    for name, t in parts.items():
        print(f"{name:<14}{t * per:14.1f}{100 * t / search:7.0f}%{nodes / t if t else 0:16,.0f}")
    rest = search - sum(parts.values())
    print(f"{'the loop':<14}{rest * per:14.1f}{100 * rest / search:7.0f}%")
    return 0


if __name__ == "__main__":
    sys.exit(main())
