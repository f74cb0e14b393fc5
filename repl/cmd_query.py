"""`recall query GOAL`: print the solutions of a goal, for scripts.

Bindings print as SWI-Prolog's top level prints them (`X = a, Y = f(b)`), one
solution per line, then `true.`/`false.` when the goal has no variables to
show; `--json` prints a JSON list of {variable: term} objects; with --store (or
$RECALL_STORE) the store's episodes are frames episode_ID. Both come
from the top level's answer printer (repl.answers), so `recall query` and
`recall repl --json` write a term alike. --memory sets the memory budget as
for `recall run`.
"""
from __future__ import annotations

import argparse
import sys

from recall.lang import InferenceLimitExceeded, PrologError, RecallError, read_term

from . import exitcodes, options
from .answers import answer_bindings
from .cmd_run import describe_error
from .loading import DEFAULT_INFERENCE_LIMIT, load_engine

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "at least one solution"),
    (exitcodes.FAILED, "no solution"),
    (exitcodes.USAGE, "an error: a syntax error in the goal or a file, an uncaught exception, a limit"),
    halt=True,
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("query", help="print the solutions of a goal (SWI-style or --json)",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("goal", metavar="GOAL", help="the goal, e.g. 'member(X, [a,b])' (final '.' optional)")
    options.add_kb(p)
    options.add_no_kb(p)
    options.add_store(p)
    options.add_json(p)
    p.add_argument("--limit", type=options.at_least(0), default=0, metavar="N",
                   help="stop after N solutions (0 = all, the default)")
    p.add_argument("--inferences", type=int, default=DEFAULT_INFERENCE_LIMIT, metavar="N",
                   help=f"inference limit (default {DEFAULT_INFERENCE_LIMIT:,}; 0 = none)")
    options.add_memory(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not options.apply_memory(args):
        return 2
    try:
        engine = load_engine(args.kb, shipped_kb=not args.no_kb, inference_limit=args.inferences)
        if not args.no_kb:
            from .kb_predicates import use_store
            use_store(engine, args.store)          # its episodes as frames episode_ID
        goal, names = read_term(args.goal, source="query", ops=engine.ops, flags=engine.flags)
    except RecallError as exc:
        print(_error_text(exc), file=sys.stderr)
        return 2
    shown = {k: v for k, v in names.items() if not k.startswith("_")}
    solutions: list[dict[str, str]] = []
    try:
        for _ in engine.run(goal):
            # the top level's answer printer (repl.answers), one line a solution
            solutions.append(answer_bindings(shown, engine.ops))
            if not args.json:
                print(", ".join(f"{k} = {v}" for k, v in solutions[-1].items()) + "." if solutions[-1]
                      else "true.")
            if args.limit and len(solutions) >= args.limit:
                break
    except (PrologError, InferenceLimitExceeded) as exc:      # Ctrl-C: exit 130 (cli.main)
        sys.stdout.flush()
        print(f"ERROR: {_error_text(exc)}", file=sys.stderr)
        return 2
    if args.json:
        import json  # only when --json asks for it
        print(json.dumps(solutions, indent=None))
    elif not solutions:
        print("false.")
    return 0 if solutions else 1


def _error_text(exc: BaseException) -> str:
    """As `recall run` says it, but the inference limit is this command's
    --inferences (its --limit counts solutions)."""
    if isinstance(exc, InferenceLimitExceeded):
        return (f"inference limit of {exc.limit:,} exceeded; raise it with --inferences N "
                f"(0 = none, or set_inference_limit/1)")
    return describe_error(exc)
