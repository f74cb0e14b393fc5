"""`recall recover SITUATION.kb`: plan a recovery from the stored episodes.

The episodes are retrieved by the failed operation and the diagnosis, their
skeletons instantiated step by step without a search where they fit (the
lookup: the features choose the bindings, logistics bridge the steps),
else adapted to the situation by the skeleton-guided search (§4), and,
when no skeleton leads there, the complete search (A* with the recovery
estimate) finds the plan; with no stored episode for the failure the
complete search plans it alone. `solved_by` says which. The plan is
checked step by step against the failure state. `--unguided` runs the
complete search alone; `--require-episode` refuses to search without an
episode (exit 3: a demonstration is needed). When no recovery can exist (a
part the recovery needs is missing, say) the answer comes at once, with
the reason.

JSON keys: episode, plan, length, solved_by ("skeleton": an episode guided
it | "fallback": episodes matched, the complete search found it | "search":
no episode matched, the complete search found it | null), reuse ("lookup":
the skeleton instantiated without a search | "search": the guided search |
null),
optimal (true only when proved: A* with the admissible recovery estimate
found the plan, or its cost meets a lower bound -- the initial estimate, or
the least f an A* round left open), cost, unsolvable, reason, expanded,
generated, seconds (grounding and search), search_seconds, valid, heuristic.
"""
from __future__ import annotations

import argparse
import sys

from . import exitcodes, options

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "a valid recovery plan"),
    (exitcodes.FAILED, "no plan found within the budget"),
    (exitcodes.USAGE, "bad input: a bad situation file or --budget, a bad store; or the memory budget reached "
                      "(--memory)"),
    (exitcodes.NEED_DEMONSTRATION, "no stored episode matches and --require-episode: a demonstration is needed"),
    (exitcodes.NO_RECOVERY, "no recovery exists (a part or resource it needs is missing)"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("recover", help="plan a recovery from a stored episode",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_situation(p)
    options.add_kb(p)
    options.add_store(p)
    p.add_argument("--unguided", action="store_true", help="the complete search alone: no skeleton")
    options.add_order(p)
    p.add_argument("--require-episode", action="store_true",
                   help="exit 3 (a demonstration is needed) instead of searching when no stored episode matches")
    options.add_heuristic(p)
    p.add_argument("--budget", type=int, default=20_000, metavar="N", help="node budget (default 20000)")
    options.add_memory(p)
    options.add_json(p)
    p.set_defaults(func=run)


def _render(info: dict) -> str:
    f = info.get("f")
    best = f" best f {f:g}," if isinstance(f, (int, float)) else ""
    return (f"{info.get('search', 'search')}: {info['expanded']} nodes,{best} "
            f"{info.get('nodes_per_s', 0):,.0f} nodes/s")


def run(args: argparse.Namespace) -> int:
    from recall.lang.memory import gc_paused

    # The set-up (the modules, the kb, the situation, the ground task) makes
    # objects that last: the collector, paused, would trace them for nothing.
    with gc_paused():
        from recall.kb.episodes import (
            EpisodeStore,
            NoEpisode,
            StoreError,
            recover_situation,
            situation_from_file,
            store_path,
        )
        from recall.lang import RecallError

        from .progress import status, wanted

    if not options.apply_memory(args):
        return exitcodes.USAGE
    if args.budget < 1:
        print("recall recover: --budget must be at least 1", file=sys.stderr)
        return exitcodes.USAGE
    try:
        with gc_paused():
            engine, domain, situation = situation_from_file(args.situation, args.id, args.kb)
    except (RecallError, OSError, MemoryError) as exc:
        print(f"recall recover: {options.error_text(exc)}", file=sys.stderr)
        return exitcodes.USAGE
    try:
        with EpisodeStore(store_path(args.store)) as store, \
                status("recovering", _render, enabled=wanted(args.json, getattr(args, "quiet", False))) as cb:
            result, eid = recover_situation(engine, domain, situation, store, guided=not args.unguided,
                                            budget=args.budget, progress=cb, require_episode=args.require_episode,
                                            order=args.order, heuristic=args.heuristic)
    except NoEpisode as exc:
        print(f"recall recover: {exc}", file=sys.stderr)
        return exitcodes.NEED_DEMONSTRATION
    except (StoreError, RecallError, MemoryError) as exc:
        print(f"recall recover: {options.error_text(exc)}", file=sys.stderr)
        return exitcodes.USAGE
    valid = result.solved and _valid(domain, situation, result)
    for warning in result.warnings:
        print(f"recall recover: warning: {warning}", file=sys.stderr)
    if args.json:
        import json  # only when --json asks for it
        print(json.dumps({"episode": eid, "plan": result.plan, "length": result.length,
                          "solved_by": result.solved_by, "reuse": result.reuse, "optimal": result.optimal,
                          "cost": result.cost,
                          "unsolvable": result.unsolvable, "reason": result.reason,
                          "expanded": result.expanded, "generated": result.generated,
                          "seconds": round(result.seconds, 4), "search_seconds": round(result.search_seconds, 4),
                          "order": args.order, "heuristic": args.heuristic, "valid": valid}, indent=2))
    else:
        if result.solved:
            for i, op in enumerate(result.plan, 1):
                print(f"{i:3d}  {op}")
        if result.unsolvable:
            print(f"no recovery exists: {result.reason}", file=sys.stderr)
        else:
            how = {"skeleton": "skeleton instantiated (lookup)" if result.reuse == "lookup" else "skeleton-guided",
                   "fallback": "complete search (the episodes did not fit)",
                   "search": "complete search (no stored episode)"}.get(result.solved_by, "search")
            proof = (" (optimal)" if result.optimal else " (not proved optimal)") if valid else ""
            print(f"{how}: {'valid plan of ' + str(result.length) + ' steps' + proof if valid else 'no plan'}; "
                  f"{result.expanded} nodes expanded in {result.seconds:.3f} s"
                  + (f" (episode {eid})" if eid is not None else "")
                  + (f"; {result.reason}" if result.reason and not valid else ""), file=sys.stderr)
    if result.unsolvable:
        return exitcodes.NO_RECOVERY
    return exitcodes.OK if valid else exitcodes.FAILED


def _valid(domain, situation, result) -> bool:
    from recall.kb.episodes import RecoveryGoal
    run = domain.replay(situation.failure, [step.op for step in result.steps])
    return run.ok and RecoveryGoal.of(domain, situation).reached(run.state)
