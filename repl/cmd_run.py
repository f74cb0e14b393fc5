"""`recall run FILE... [-g GOAL]`: like `swipl -g GOAL -t halt FILE...`.

Only what the program writes goes to stdout; messages go to stderr. Exit
status: 0 when the goal succeeds, 1 when it fails, 2 on an error (a syntax
error in a file, an uncaught exception, a limit), or the code given to halt/1.
"""
from __future__ import annotations

import argparse
import sys

from recall.lang import Halt, InferenceLimitExceeded, Interrupted, PrologError, RecallError, read_term
from recall.lang.consult import run_initialization
from recall.lang.writer import writeq

from .loading import load_engine


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="consult files and run a goal, like swipl -g GOAL -t halt",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", metavar="FILE", help="Prolog/.kb files to consult, in order")
    p.add_argument("-g", "--goal", help="goal to run (default: the files' initialization/1 directives)")
    p.add_argument("--limit", type=int, default=0, metavar="N",
                   help="inference limit for the goal (0 = none, the default, as in swipl)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        engine = load_engine(args.files, inference_limit=args.limit)
    except RecallError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    except Halt as exc:
        return exc.code
    goals = run_initialization(engine)
    try:
        if args.goal is None:
            # As swipl: initialization/1 goals run after loading; a failing one
            # is reported and the run goes on; initialization(G, main) halts after G.
            for goal, source, line, when in goals:
                ok = _run_goal(engine, goal, f"{source}:{line}")
                if when == "main":
                    return 0 if ok else 1
            return 0
        for goal, source, line, _ in goals:
            _run_goal(engine, goal, f"{source}:{line}")
        try:
            goal, _ = read_term(args.goal, source="-g", ops=engine.ops, flags=engine.flags)
        except RecallError as exc:
            print(str(exc), file=sys.stderr)
            return 2
        return 0 if _run_goal(engine, goal, f"-g {args.goal}") else 1
    except Halt as exc:
        return exc.code
    except _GoalError:
        return 2
    finally:
        sys.stdout.flush()


class _GoalError(Exception):
    pass


def _run_goal(engine, goal, where: str) -> bool:
    try:
        ok = engine.once(goal)
    except PrologError as exc:
        sys.stdout.flush()
        print(f"ERROR: {where}: {exc}", file=sys.stderr)
        raise _GoalError() from None
    except (InferenceLimitExceeded, Interrupted) as exc:
        sys.stdout.flush()
        print(f"ERROR: {where}: {exc}", file=sys.stderr)
        raise _GoalError() from None
    if not ok:
        sys.stdout.flush()
        print(f"Warning: {where}: goal failed: {writeq(goal)}", file=sys.stderr)
    return ok
