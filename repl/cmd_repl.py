"""`recall repl [FILE...]` (and plain `recall`): the Prolog-like top level.

The shipped Cranfield kb is loaded first (the files `kb.default_kb_files()`
lists, if the kb package provides it), then each FILE is consulted. With
`--no-kb` the engine starts with the language's library only.

On a terminal this is the interactive top level (repl.toplevel). When
standard input is not a terminal (`recall < queries.pl`), queries are read
from it and the first answer of each is printed without prompts, as
SWI-Prolog does; `halt.` sets the exit code. A closed standard input is an
empty one; a closed output pipe (`| head -1`) ends the session quietly.
With `--json` the queries are always read as lines from standard input and
each gives one JSON object on its own line:
{"query", "solved", "bindings" (name -> writeq text), "more", "error", "output"}.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any, TextIO

from . import exitcodes, options
from .toplevel import DEFAULT_INFERENCE_LIMIT, TopLevel

DESCRIPTION = ("Open the top level: ?- queries against the Cranfield kb (loaded unless --no-kb) "
               "and the FILEs given. Reads queries from standard input when it is not a terminal "
               "and prints the first answer of each; with --json, one JSON object per query (its "
               "first answer).")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="*", metavar="FILE", help="files to consult (.kb or .pl)")
    options.add_no_kb(p)
    p.add_argument("--limit", type=int, default=DEFAULT_INFERENCE_LIMIT, metavar="N",
                   help=f"inference limit per query (default {DEFAULT_INFERENCE_LIMIT:,}; 0 = none)")
    p.add_argument("-q", "--quiet", action="store_true", help="no banner")
    options.add_store(p)
    options.add_json(p)
    options.add_memory(p)


EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "the end of the input (Ctrl-D), or halt/0"),
    (exitcodes.USAGE, "bad usage (an option, a --memory size) or unreadable standard input"),
    halt=True,
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser("repl", help="the Prolog-like top level (also: recall with no command)",
                              description=DESCRIPTION)
    add_arguments(p)
    p.set_defaults(func=run_cli)


def run_cli(args: argparse.Namespace) -> int:
    """The command itself: the process gets the memory budget (--memory), then the top level."""
    return run(args) if options.apply_memory(args) else 2


def load_kb(top: TopLevel) -> bool:
    """Consult the shipped kb as kb.load does (each file's errors reported,
    the rest still loaded), then run the product check on it; then read the
    shipped diagnosis model in, as data (repl.loading.add_diagnosis_model)."""
    from recall import kb
    from recall.kb import ProductError, check
    kb.install(top.e)
    ok = True
    for path in kb.default_kb_files():
        ok = top.consult(path) and ok
    try:
        check(top.e)
    except ProductError as e:
        top.warn(f"% {e}")
        ok = False
    from recall.lang import RecallError

    from .loading import add_diagnosis_model
    try:
        add_diagnosis_model(top.e)      # as data: listing(diagnosis_rule), show_frame(dnode_0)
    except RecallError as e:
        top.warn(f"% {e}")
        ok = False
    return ok


def load_store(top: TopLevel, store: str | None) -> None:
    """The episodes of the store named by --store or $RECALL_STORE, as the
    frames episode_ID (repl.kb_predicates.use_store); a store that cannot
    be read is said, and the top level goes on without it."""
    from recall.lang import RecallError

    from .kb_predicates import use_store
    try:
        use_store(top.e, store)
    except RecallError as e:
        top.warn(f"% {e}")


def make_toplevel(args: argparse.Namespace, *, stdin: TextIO | None = None, stdout: TextIO | None = None,
                  stderr: TextIO | None = None, interactive: bool | None = None, **kwargs: Any) -> TopLevel:
    from recall.lang import Engine
    stdin = stdin if stdin is not None else sys.stdin
    json_output = bool(getattr(args, "json", False))
    if interactive is None:
        try:
            interactive = stdin is not None and stdin.isatty() and not json_output
        except (AttributeError, ValueError):
            interactive = False
    engine = Engine()
    top = TopLevel(engine, out=stdout, err=stderr, interactive=interactive,
                   inference_limit=args.limit, banner=not getattr(args, "quiet", False),
                   json_output=json_output,
                   debug=bool(getattr(args, "debug", False) or getattr(args, "verbose", 0)), **kwargs)
    if not args.no_kb:
        load_kb(top)
        load_store(top, getattr(args, "store", None))
    for path in args.files:
        top.consult(path)
    return top


def run(args: argparse.Namespace, *, stdin: TextIO | None = None, stdout: TextIO | None = None,
        stderr: TextIO | None = None, interactive: bool | None = None, **kwargs: Any) -> int:
    from recall.lang import Halt
    stdin = stdin if stdin is not None else sys.stdin
    try:
        top = make_toplevel(args, stdin=stdin, stdout=stdout, stderr=stderr,
                            interactive=interactive, **kwargs)
    except Halt as h:          # halt/0 in a consulted file
        return h.code
    return top.run(stdin)


def run_default(quiet: bool = False, debug: bool = False) -> int:
    """`recall` with no command: the top level with the kb loaded."""
    args = parse_args(["--quiet"] if quiet else [])
    args.debug = debug
    return run(args)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="recall repl", description=DESCRIPTION)
    add_arguments(p)
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    """`python -m recall.repl.cmd_repl ARGS` is `recall repl ARGS`."""
    from .cli import main as cli_main
    return cli_main(["repl", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
