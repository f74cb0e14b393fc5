"""The recovery estimate against exact optima, on a kept campaign.

    python bench/recover.py --campaign --keep DIR     # once: the situations
    python bench/admissible.py DIR --max-cost 16

For every situation of DIR whose recovery A* (with the estimate) finds in at
most --max-cost steps, a uniform-cost search (no estimate: exact, but slow)
finds the optimum too. The estimate must be at most the optimum at the start,
and A*'s plan must be as short: a mismatch is printed and counted. Figures:
situations checked, mismatches, and the two searches' nodes and seconds.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from recall.kb.episodes.recovery import RecoveryProblem, plan_recovery
from recall.kb.episodes.service import situation_from_file
from recall.kb.episodes.situations import goal_of
from recall.kb.planning.search import best_first


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("dir", help="a directory of situation files (bench/recover.py --keep)")
    ap.add_argument("--max-cost", type=int, default=16, help="check the situations A* solves in at most N steps")
    ap.add_argument("--budget", type=int, default=300_000, help="node budget of the uniform-cost search")
    args = ap.parse_args()
    files = sorted(Path(args.dir).glob("*.kb"))
    if not files:
        print(f"no situation files in {args.dir}", file=sys.stderr)
        return 2
    checked = mismatches = over = 0
    nodes = {"astar": 0, "uniform": 0}
    secs = {"astar": 0.0, "uniform": 0.0}
    for path in files:
        _, domain, s = situation_from_file(str(path))
        t = time.perf_counter()
        r = plan_recovery(domain, s.failure, s.failed_op, s.diagnosis, s.expected, guided=False)
        if not r.solved or r.cost > args.max_cost:
            continue
        secs["astar"] += time.perf_counter() - t
        nodes["astar"] += r.expanded
        p = RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))
        t = time.perf_counter()
        exact = best_first(p.task, p.start, p.reached, lambda b: 0 if p.estimate(b) is not None else None,
                           max_expansions=args.budget)
        secs["uniform"] += time.perf_counter() - t
        nodes["uniform"] += exact.expanded
        if not exact.solved:
            over += 1
            continue
        checked += 1
        if r.cost != exact.cost or (r.initial_estimate or 0) > exact.cost:
            mismatches += 1
            print(f"MISMATCH {path.stem}: estimate {r.initial_estimate}, A* {r.cost}, optimum {exact.cost}",
                  flush=True)
    print(f"{checked} situations checked (optimum <= {args.max_cost}), {mismatches} mismatches, "
          f"{over} over the uniform-cost budget")
    print(f"A*: {nodes['astar']} nodes in {secs['astar']:.1f} s; uniform cost: {nodes['uniform']} nodes in "
          f"{secs['uniform']:.1f} s ({nodes['uniform'] / max(nodes['astar'], 1):.0f}x the nodes)")
    return 1 if mismatches else 0


if __name__ == "__main__":
    raise SystemExit(main())
