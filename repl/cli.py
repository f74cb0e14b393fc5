"""The `recall` command line: one subcommand per module, wired here.

Each command module exposes `register(subparsers)` which adds its parser and
sets `func` to a callable taking the parsed namespace and returning an exit
code (`recall.repl.exitcodes`). Keeping commands in their own modules keeps
this file a table.
"""
from __future__ import annotations

import argparse
import importlib
import logging
import sys

from . import exitcodes

# Command modules, in the order `recall --help` lists them.
COMMANDS: list[str] = [
    "recall.repl.cmd_demo",
    "recall.repl.cmd_diagnose",
    "recall.repl.cmd_run",
    "recall.repl.cmd_query",
    "recall.repl.cmd_plan",
    "recall.repl.cmd_pddl",
    "recall.repl.cmd_learn",
    "recall.repl.cmd_recover",
    "recall.repl.cmd_sim",
    "recall.repl.cmd_supervise",
    "recall.repl.cmd_campaign",
    "recall.repl.cmd_repl",
]


def build_parser() -> argparse.ArgumentParser:
    from recall import __version__

    parser = argparse.ArgumentParser(
        prog="recall",
        description="Plan, simulate and supervise the Cranfield assembly cell, "
        "and learn failure-recovery episodes.",
        epilog=exitcodes.help_text() + "\n\nenvironment: NO_COLOR (plain output), RECALL_STORE (episode store)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"recall {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv: debug)")
    parser.add_argument("-q", "--quiet", action="store_true", help="log errors only; no progress display")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def _configure_logging(args: argparse.Namespace) -> None:
    level = logging.ERROR if args.quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)]
    logging.basicConfig(level=level, format="recall: %(levelname)s: %(message)s", stream=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    _configure_logging(args)
    if not getattr(args, "func", None):
        # `recall` alone opens the top level, as `swipl` does.
        from recall.lang.memory import apply_budget
        from recall.repl.cmd_repl import run_default
        apply_budget(None)
        return run_default()
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("recall: interrupted", file=sys.stderr)
        return exitcodes.INTERRUPTED
    except BrokenPipeError:
        return exitcodes.OK
    except Exception as exc:            # last resort: one line, the code says "bug", not "false"
        if args.debug or args.verbose:
            raise
        print(f"recall: internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)",
              file=sys.stderr)
        return exitcodes.INTERNAL


if __name__ == "__main__":
    sys.exit(main())
