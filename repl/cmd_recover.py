"""`recall recover SITUATION.kb`: plan a recovery from a stored episode.

The episode is retrieved by the failed operation and the diagnosis, its
skeleton adapted to the situation by the skeleton-guided search (§4), and
the plan checked step by step against the failure state. `--unguided` runs
the baseline instead: A* with the nominal estimate, no skeleton, under a node
budget. Exit: 0 a valid plan, 1 no plan found, 2 bad input, 3 no stored
episode matches (a demonstration is needed).
"""
from __future__ import annotations

import argparse
import json
import sys

from .cmd_learn import add_situation_args


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("recover", help="plan a recovery from a stored episode",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_situation_args(p, "a situation file")
    p.add_argument("--unguided", action="store_true", help="the baseline: no skeleton, nominal estimate")
    p.add_argument("--budget", type=int, default=20_000, metavar="N", help="node budget (default 20000)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from recall.kb.episode_service import NoEpisode, recover_situation, situation_from_file, store_path
    from recall.kb.memory import EpisodeStore, StoreError
    from recall.kb.operators import OperatorError
    from recall.kb.planner import PlanningError
    from recall.lang import RecallError

    try:
        engine, domain, situation = situation_from_file(args.situation, args.id)
    except (RecallError, OperatorError, PlanningError, OSError) as exc:
        print(f"recall recover: {exc}", file=sys.stderr)
        return 2
    try:
        with EpisodeStore(store_path(args.store)) as store:
            result, eid = recover_situation(engine, domain, situation, store,
                                            guided=not args.unguided, budget=args.budget)
    except NoEpisode as exc:
        print(f"recall recover: {exc}", file=sys.stderr)
        return 3
    except (StoreError, RecallError) as exc:
        print(f"recall recover: {exc}", file=sys.stderr)
        return 2
    valid = result.solved and _valid(domain, situation, result)
    if args.json:
        print(json.dumps({"episode": eid, "plan": result.plan, "length": result.length,
                          "expanded": result.expanded, "seconds": round(result.seconds, 4),
                          "valid": valid}, indent=2))
    else:
        if result.solved:
            for i, op in enumerate(result.plan, 1):
                print(f"{i:3d}  {op}")
        how = "skeleton-guided" if not args.unguided else "unguided"
        print(f"{how}: {'valid plan of ' + str(result.length) + ' steps' if valid else 'no plan'}; "
              f"{result.expanded} nodes expanded in {result.seconds:.3f} s"
              + (f" (episode {eid})" if eid is not None else ""), file=sys.stderr)
    return 0 if valid else 1


def _valid(domain, situation, result) -> bool:
    from recall.kb.situations import RecoveryGoal
    state = situation.failure
    for step in result.steps:
        check, applied = domain.check_step(state, step.op)
        if not check.ok:
            return False
        state = domain.apply(state, applied)
    return RecoveryGoal.of(domain, situation).reached(state)
