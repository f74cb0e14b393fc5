"""`recall learn SITUATION.kb`: learn a recovery episode from a demonstration.

The situation file holds facts only, read as data, never run:

    failure_situation(Id, Problem, Diagnosis, FailedOp).
    plan_before_failure(Id, Problem, [Op, ...]).   % the plan up to FailedOp
    recovery_demonstration(Id, [Op, ...]).         % the expert's recovery
    failure_observation(Id, Delete, Add).          % optional: beyond the diagnosis

(`recall demo --list-files` lists the shipped situation files; section 12
of docs/new_product.md in the source tree says how to write one.)

The demonstration is validated first -- an invalid one is rejected with its
first failing step and unmet condition, and nothing is stored -- then
generalized, abstracted, given features and clustered, stored, and printed
in the layout of the paper's Fig. 7; --json prints {key, skeleton,
episode}: the generalized (failed operation, diagnosis), the abstract
skeleton and the stored episode's id.
"""
from __future__ import annotations

import argparse
import json
import sys

from . import exitcodes, options

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "the episode was stored"),
    (exitcodes.FAILED, "the demonstration is invalid (its first failing step is said); nothing stored"),
    (exitcodes.USAGE, "bad input: a bad situation file, one without a demonstration, a bad store"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("learn", help="learn a recovery episode from a demonstration",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_situation(p)
    options.add_kb(p)
    options.add_store(p)
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from recall.kb import OperatorError
    from recall.kb.episodes import (
        DemonstrationError,
        EpisodeStore,
        StoreError,
        learn_and_store,
        show_episode,
        situation_from_file,
        skeleton_json,
        store_path,
    )
    from recall.kb.planning import PlanningError
    from recall.lang import RecallError

    try:
        engine, domain, situation = situation_from_file(args.situation, args.id, args.kb)
    except (RecallError, OperatorError, PlanningError, OSError) as exc:
        print(f"recall learn: {exc}", file=sys.stderr)
        return 2
    if not situation.demonstration:
        print(f"recall learn: {args.situation}: situation {situation.id} has no "
              f"recovery_demonstration/2 to learn from", file=sys.stderr)
        return 2
    try:
        with EpisodeStore(store_path(args.store)) as store:
            episode, eid = learn_and_store(domain, situation, store)
    except DemonstrationError as exc:
        print(f"recall learn: {args.situation}: rejected, nothing stored: {exc}", file=sys.stderr)
        return 1
    except (StoreError, RecallError) as exc:
        print(f"recall learn: {exc}", file=sys.stderr)
        return 2
    if args.json:
        from recall.lang.writer import Writer
        w = Writer(True, var_names=episode.names)
        print(json.dumps({"key": {"failed_op": w.text(episode.fop), "diagnosis": w.text(episode.fdg)},
                          "skeleton": skeleton_json(episode), "episode": eid}, indent=2))
    else:
        print(show_episode(episode))
        print(f"\nstored as episode {eid} in {store_path(args.store)}", file=sys.stderr)
    return 0
