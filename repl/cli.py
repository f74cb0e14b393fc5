"""The `recall` command line: one subcommand per module, wired here.

Each command module exposes `register(subparsers)` which adds its parser and
sets `func` to a callable taking the parsed namespace and returning an exit
code. Keeping commands in their own modules keeps this file a table.
"""
from __future__ import annotations

import argparse
import importlib
import sys

# Command modules, in the order `recall --help` lists them.
COMMANDS: list[str] = [
    "recall.repl.cmd_demo",
    "recall.repl.cmd_run",
    "recall.repl.cmd_query",
    "recall.repl.cmd_plan",
    "recall.repl.cmd_pddl",
    "recall.repl.cmd_learn",
    "recall.repl.cmd_recover",
    "recall.repl.cmd_sim",
    "recall.repl.cmd_repl",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="recall",
        description="Plan, simulate and supervise the Cranfield assembly cell, "
        "and learn failure-recovery episodes.",
    )
    from recall import __version__
    parser.add_argument("--version", action="version", version=f"recall {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        # `recall` alone opens the top level, as `swipl` does.
        from recall.repl.cmd_repl import run_default
        return run_default()
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("recall: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())
