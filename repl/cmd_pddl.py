"""`recall pddl OUTDIR`: the kb's operators and a problem as PDDL files.

Typed ADL by default (quantified and negative preconditions, as the kb has
them); `--strips` grounds those so that STRIPS planners (pyperplan) run it.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import exitcodes, options

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "the files were written"),
    (exitcodes.USAGE, "bad input (an unknown problem, a bad kb file or operator) or an unwritable OUTDIR"),
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "pddl", help="export the operators and a problem as PDDL",
        description="Write OUTDIR/domain.pddl and OUTDIR/problem.pddl for a problem, so that "
                    "other planners (Fast Downward, pyperplan) can run it; --json prints {domain, "
                    "problem, problem_name, strips, situation}.")
    p.add_argument("outdir", help="directory for domain.pddl and problem.pddl")
    options.add_problem(p)
    options.add_kb(p)
    p.add_argument("--strips", action="store_true",
                   help="ground quantified and negative preconditions (STRIPS + typing)")
    p.add_argument("--situation", metavar="SITUATION.kb",
                   help="export the recovery problem of a failure situation instead (failure state "
                        "-> the state the nominal plan expected; ADL)")
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from recall.kb import OperatorError, load_engine
    from recall.kb.planning import PlanningError, write_pddl
    from recall.lang import RecallError

    try:
        if args.situation:
            from recall.kb.episodes import situation_from_file, write_recovery_pddl
            if args.strips:
                print("recall pddl: --situation exports ADL only (the recovery goal is quantified)",
                      file=sys.stderr)
                return 2
            engine, _domain, situation = situation_from_file(args.situation, kb_files=args.kb)
            dom, prob = write_recovery_pddl(engine, situation, args.outdir)
            problem = None
        else:
            engine = load_engine(args.kb)
            from recall.kb.planning import default_problem
            problem = args.problem if args.problem is not None else default_problem(engine)
            dom, prob = write_pddl(engine, problem, args.outdir, strips=args.strips)
    except (RecallError, OperatorError, PlanningError) as e:
        print(f"recall pddl: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"recall pddl: cannot write {args.outdir}: {e.strerror}", file=sys.stderr)
        return 2
    if getattr(args, "json", False):
        import json
        print(json.dumps({"domain": str(dom), "problem": str(prob), "problem_name": problem,
                          "strips": bool(args.strips), "situation": args.situation}))
    else:
        print(f"wrote {dom} and {prob}")
    return 0
