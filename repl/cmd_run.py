"""`recall run FILE... [-g GOAL]`: like `swipl -g GOAL -t halt FILE...`.

Only what the program writes goes to stdout; messages go to stderr.

A runaway program stops with an error, not by taking the machine: the run
has an inference limit (--limit, 0 lifts it) and a memory budget (--memory,
like swipl's --stack-limit; set_prolog_flag(stack_limit, Bytes) changes it
from the program), over which resource_error(memory) is raised.

--json prints one JSON object: files, goal, exit_code, result (true, false,
error or halt), output (what the program wrote), messages (warnings and
errors).
"""
from __future__ import annotations

import argparse
import sys

from recall.lang import Halt, InferenceLimitExceeded, PrologError, RecallError, read_term
from recall.lang.consult import run_initialization
from recall.lang.memory import format_size, memory_limit
from recall.lang.writer import writeq

from . import exitcodes, options
from .loading import load_engine

RUN_INFERENCE_LIMIT = 1_000_000_000   # about half an hour: ends a runaway, not a real program


EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "the goal succeeded"),
    (exitcodes.FAILED, "the goal failed"),
    (exitcodes.USAGE, "an error: a syntax error in a file, an uncaught exception, a limit"),
    halt=True,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="consult files and run a goal, like swipl -g GOAL -t halt",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("files", nargs="+", metavar="FILE", help="Prolog/.kb files to consult, in order")
    p.add_argument("-g", "--goal", help="goal to run (default: the files' initialization/1 directives)")
    p.add_argument("--limit", type=int, default=RUN_INFERENCE_LIMIT, metavar="N",
                   help=f"inference limit per goal (default {RUN_INFERENCE_LIMIT:,}; 0 = none)")
    options.add_memory(p)
    options.add_json(p)
    p.set_defaults(func=run)


def describe_error(exc: BaseException) -> str:
    """An error's one-line text; a full memory budget says how to raise it."""
    text = str(exc)
    if isinstance(exc, PrologError) and "resource_error(memory)" in writeq(exc.term):
        text += f" (the memory budget is {format_size(memory_limit())}; raise it with --memory SIZE)"
    return text


def run(args: argparse.Namespace) -> int:
    if getattr(args, "json", False):
        return run_json(args)
    return run_program(args)


def run_json(args: argparse.Namespace) -> int:
    """The run with what it writes and says captured, reported as JSON."""
    import io
    import json
    from contextlib import redirect_stderr, redirect_stdout

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        code = run_program(args)
    result = {0: "true", 1: "false", 2: "error"}.get(code, "halt")
    print(json.dumps({"files": args.files, "goal": args.goal, "exit_code": code, "result": result,
                      "output": out.getvalue(), "messages": err.getvalue().splitlines()}))
    return code


def run_program(args: argparse.Namespace) -> int:
    if not options.apply_memory(args):
        return 2
    try:
        engine = load_engine(args.files, inference_limit=args.limit)
    except RecallError as exc:
        print(describe_error(exc), file=sys.stderr)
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
        print(f"ERROR: {where}: {describe_error(exc)}", file=sys.stderr)
        raise _GoalError() from None
    except InferenceLimitExceeded as exc:      # Ctrl-C: exit 130 (cli.main)
        sys.stdout.flush()
        print(f"ERROR: {where}: {exc}", file=sys.stderr)
        raise _GoalError() from None
    if not ok:
        sys.stdout.flush()
        print(f"Warning: {where}: goal failed: {writeq(goal)}", file=sys.stderr)
    return ok
