"""The `recall` command line: one subcommand per module, wired here.

Each command module exposes `register(subparsers)` which adds its parser and
sets `func` to a callable taking the parsed namespace and returning an exit
code (`recall.repl.exitcodes`). Keeping commands in their own modules keeps
this file a table.

Only the module of the command being run is imported (`recall query` never
loads the top level's prompt-toolkit, the simulator or rich): the other
commands get a bare parser under their name, which is all argparse needs to
route. `recall --help` (or no recognisable command) imports them all to list
their help.

Each command module declares its exit codes (`EXIT_CODES`, an
`exitcodes.ExitCodes`) beside `register()`; its --help prints them.

Every failure ends in one line on stderr and an exit code from the table: a
`RecallError` that reaches this level is bad input (exit 2), any other
exception is a bug (exit 70, the traceback with --debug or -v), a closed
output pipe ends quietly as a tool killed by SIGPIPE would (exit 141).
"""
from __future__ import annotations

import argparse
import codecs
import contextlib
import gc
import importlib
import os
import signal
import sys
from collections.abc import Iterator
from typing import Any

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
    "recall.repl.cmd_episodes",
    "recall.repl.cmd_sim",
    "recall.repl.cmd_supervise",
    "recall.repl.cmd_campaign",
    "recall.repl.cmd_fleet",
    "recall.repl.cmd_cell",
    "recall.repl.cmd_repl",
]
REPL_COMMAND = "recall.repl.cmd_repl"      # what `recall` alone runs

GLOBAL_FLAGS = {"-v", "--verbose", "-q", "--quiet", "--debug"}


def command_name(module: str) -> str:
    """`recall.repl.cmd_plan` -> `plan`."""
    return module.rsplit(".", 1)[-1].removeprefix("cmd_")


def command_module(name: str) -> str:
    """`plan` -> `recall.repl.cmd_plan`, the module in COMMANDS of that command."""
    return next(m for m in COMMANDS if command_name(m) == name)


def command_codes(name: str) -> list[int]:
    """The exit codes a command can end with: those its module declares
    (EXIT_CODES, beside its register()) and those every command has."""
    return _declared(importlib.import_module(command_module(name))).codes()


def _declared(command: object) -> exitcodes.ExitCodes:
    """A command module's EXIT_CODES; one that declares none (a plugin, a
    test's) is shown the whole table, as it may end with any of them."""
    return getattr(command, "EXIT_CODES", exitcodes.UNDECLARED)


def wanted_command(argv: list[str]) -> str | None:
    """The command named on the line, found without importing any command:
    the first word after the global flags, if it is one of COMMANDS."""
    names = {command_name(m) for m in COMMANDS}
    for word in argv:
        if word in GLOBAL_FLAGS or (word.startswith("-") and not word.startswith("--")
                                    and set(word[1:]) <= {"v", "q"} and len(word) > 1):
            continue
        return word if word in names else None
    return None


# Every variable recall reads, for `recall --help` (tests/repl/test_cli.py
# checks that each RECALL_* the code reads is named here).
ENVIRONMENT_HELP = ("environment: NO_COLOR (plain output), RECALL_STORE (episode store), RECALL_STORE_TIMEOUT "
                    "(seconds to wait for a locked store), RECALL_CLAIM_WAIT (seconds to wait for another supervisor's "
                    "demonstration of a failure's family; default 120), RECALL_CACHE_DIR (the cache of parsed files and "
                    "ground tasks; default $XDG_CACHE_HOME/recall/parsed), RECALL_NO_CACHE=1 (no cache), "
                    "RECALL_CACHE_MAX_MB (each cache directory's budget; default 1024, 0: none), "
                    "RECALL_DEBUG=1 (the top level shows an internal error's traceback)")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The whole parser, or -- with `only` -- the full parser of that command
    and a bare one (name only) for each of the others."""
    parser = argparse.ArgumentParser(
        prog="recall",
        description="Plan, simulate and supervise the Cranfield assembly cell, "
        "and learn failure-recovery episodes.",
        epilog=exitcodes.help_text() + "\n\n" + ENVIRONMENT_HELP,
        formatter_class=sized(argparse.RawDescriptionHelpFormatter),
    )
    parser.add_argument("--version", action=_Version, nargs=0, help="show the version and exit")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="log more (-vv: debug)")
    parser.add_argument("-q", "--quiet", action="store_true", help="log errors only; no progress display")
    parser.add_argument("--debug", action="store_true", help="show the traceback of an internal error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", action=_SizedSubParsers)
    for module in COMMANDS:
        name = command_name(module)
        if only is not None and name != only:
            sub.add_parser(name, add_help=False)
            continue
        command = importlib.import_module(module)
        command.register(sub)
        _document_exit_codes(sub.choices[name], _declared(command))
    return parser


def _columns() -> int:
    """The terminal's width as shutil.get_terminal_size gives it ($COLUMNS,
    else stdout's terminal, else 80), without importing shutil (with bz2
    and lzma) at every start: argparse asks for a formatter, and so for the
    width, at every add_argument."""
    try:
        columns = int(os.environ.get("COLUMNS", 0))
    except ValueError:
        columns = 0
    if columns <= 0:
        try:
            columns = os.get_terminal_size(sys.__stdout__.fileno()).columns
        except (AttributeError, ValueError, OSError):
            columns = 0
    return columns if columns > 0 else 80


_SIZED: dict[type, type] = {}


def sized(formatter: type) -> type:
    """`formatter` (an argparse HelpFormatter class) given the width argparse
    would compute (the columns less 2) when none is given."""
    made = _SIZED.get(formatter)
    if made is None:
        class Sized(formatter):  # type: ignore[valid-type,misc]
            def __init__(self, prog: str, indent_increment: int = 2, max_help_position: int = 24,
                         width: int | None = None) -> None:
                super().__init__(prog, indent_increment, max_help_position,
                                 _columns() - 2 if width is None else width)
        Sized.__name__ = Sized.__qualname__ = formatter.__name__
        made = _SIZED[formatter] = Sized
    return made


class _SizedSubParsers(argparse._SubParsersAction):
    """Subcommand parsers whose formatter is sized (see _columns)."""

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        kwargs["formatter_class"] = sized(kwargs.get("formatter_class", argparse.HelpFormatter))
        return super().add_parser(name, **kwargs)


class _Version(argparse.Action):
    """--version, with the version looked up only when asked for."""

    def __call__(self, parser: argparse.ArgumentParser, *args: object) -> None:
        import recall
        print(f"recall {recall.__version__}")
        parser.exit()


def _document_exit_codes(p: argparse.ArgumentParser, codes: exitcodes.ExitCodes) -> None:
    """Append the command's declared exit codes to its --help, and to its
    subcommands' (`recall diagnose train --help`)."""
    p.formatter_class = sized(argparse.RawDescriptionHelpFormatter)
    text = codes.help_text()
    p.epilog = (p.epilog.rstrip("\n") + "\n\n" + text) if p.epilog else text
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for nested in action.choices.values():
                _document_exit_codes(nested, codes)


LOG_FORMAT = "recall: %(levelname)s: %(message)s"


def _configure_logging(args: argparse.Namespace) -> None:
    """The log level of -v/-q, set when logging is first imported: most
    commands never log, and importing logging (with traceback, threading,
    string) is a tenth of a short command's start-up."""
    level = 40 if args.quiet else (30, 20, 10)[min(args.verbose, 2)]     # ERROR; WARNING, INFO, DEBUG
    if "logging" in sys.modules:
        sys.modules["logging"].basicConfig(level=level, format=LOG_FORMAT, stream=sys.stderr)
    elif not any(isinstance(f, _ConfigureLogging) for f in sys.meta_path):
        sys.meta_path.insert(0, _ConfigureLogging(level))


class _ConfigureLogging:
    """An import hook that configures logging right after it is imported
    (then leaves sys.meta_path): whoever imports it first gets it configured."""

    def __init__(self, level: int) -> None:
        self.level = level

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if name != "logging":
            return None
        sys.meta_path.remove(self)
        import importlib.util
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None:
            spec.loader = _Configured(spec.loader, self.level)
        return spec


class _Configured:
    """A loader that runs the real one, then logging.basicConfig."""

    def __init__(self, loader: Any, level: int) -> None:
        self.loader, self.level = loader, level

    def create_module(self, spec: Any) -> Any:
        return self.loader.create_module(spec)

    def exec_module(self, module: Any) -> None:
        self.loader.exec_module(module)
        module.basicConfig(level=self.level, format=LOG_FORMAT, stream=sys.stderr)


def reopen_closed_std_streams() -> None:
    """Give a closed stdin/stdout/stderr (`recall <&-`) /dev/null instead:
    closed stdin reads as end of input, and no file opened later (the
    episode store) can take descriptor 0, 1 or 2 by accident."""
    for fd, name, mode in ((0, "stdin", "r"), (1, "stdout", "w"), (2, "stderr", "w")):
        try:
            os.fstat(fd)
            continue
        except OSError:
            pass
        null = os.open(os.devnull, os.O_RDWR)
        if null != fd:
            os.dup2(null, fd)
            os.close(null)
        if getattr(sys, name) is None:
            setattr(sys, name, open(fd, mode, encoding="utf-8", errors="replace", closefd=False))


def _unencodable(exc: UnicodeError) -> tuple[bytes | str, int]:
    """Output error handler: a byte that came in undecodable (a command-line
    argument, as `surrogateescape` keeps it) goes out as that byte again;
    any other character the encoding lacks is written as a \\uXXXX escape."""
    if not isinstance(exc, UnicodeEncodeError):
        raise exc
    out = bytearray()
    for ch in exc.object[exc.start:exc.end]:
        code = ord(ch)
        out += bytes([code - 0xDC00]) if 0xDC80 <= code <= 0xDCFF else f"\\u{code:04x}".encode()
    return bytes(out), exc.end


codecs.register_error("recall.output", _unencodable)


def tolerant_output() -> None:
    """Writing an answer must never fail on its characters, whatever the
    locale's encoding (a strict UTF-8 stdout refuses lone surrogates)."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.reconfigure(errors="recall.output")
        except (AttributeError, ValueError, OSError):
            pass


def silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so that the interpreter's
    final flush cannot raise again (and print 'Exception ignored ...')."""
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, sys.stdout.fileno())
        os.close(null)
    except (OSError, ValueError, AttributeError):
        pass


def interrupted(label: str, exc: KeyboardInterrupt) -> int:
    """Say that the command was stopped; its code, 128 + the signal: 130 for
    Ctrl-C, 143 for SIGTERM."""
    signum = getattr(exc, "signum", signal.SIGINT)
    _say(f"{label}: " + ("interrupted" if signum == signal.SIGINT else f"terminated ({signal.Signals(signum).name})"))
    return exitcodes.TERMINATED if signum == signal.SIGTERM else exitcodes.INTERRUPTED


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """While a command runs, SIGTERM and SIGINT raise lang.errors.Interrupted,
    with the signal's number (remembered too: raised inside a cffi callback
    of the cell's physics, it would be dropped there, so the dispatcher
    raises it again after the elementary operation): the command stops
    the same way -- its transactions rolled back, its files closed, a
    campaign's partial summary printed -- and ends with 143. Not for the top
    level, whose Ctrl-C stops a query only (SIGTERM keeps its default
    action there), nor off the main thread, where no handler can be set."""
    from recall.lang.errors import Interrupted, clear_pending, note_signal

    def handler(signum: int, _frame: Any) -> None:
        note_signal(signum)              # in case a C callback drops the exception (errors.raise_pending)
        raise Interrupted(signum)
    try:
        previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
    except ValueError:                       # not the main thread
        yield
        return
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
        clear_pending()


def main(argv: list[str] | None = None) -> int:
    """The command line (`argv`, default sys.argv): its exit code. Called
    for the process (no `argv`), it ends by freezing the collector: the
    interpreter's last collection would only trace every object (the kb's
    clauses, a search's states) that the exit frees anyway -- a tenth of a
    short command's wall time."""
    if argv is not None:
        return _main(list(argv))
    gc.disable()            # until the command runs: see _main
    try:
        return _main(sys.argv[1:], paused=True)
    finally:
        gc.freeze()


def _main(argv: list[str], paused: bool = False) -> int:
    """The command line, run. A process starts with the collector off
    (main, `paused`): importing the command's modules and parsing the line
    make only objects that last, and the collections they would set off (a
    tenth of `recall query true`) free nothing; it is on again when the
    command runs."""
    reopen_closed_std_streams()
    tolerant_output()
    debug = "--debug" in argv              # until the line is parsed
    label = "recall"
    try:
        args = build_parser(wanted_command(argv)).parse_args(argv)   # --help prints here
        _configure_logging(args)
        debug = bool(args.debug or args.verbose)
        label = f"recall {args.command}" if getattr(args, "command", None) else "recall"
        if paused:
            gc.enable()
        if not getattr(args, "func", None):
            # `recall` alone opens the top level, as `swipl` does (its module
            # found through the table, as every command's is: cmd_repl's
            # `python -m` entry comes back here).
            from recall.lang.memory import apply_budget
            apply_budget(None)
            return importlib.import_module(REPL_COMMAND).run_default(quiet=args.quiet, debug=debug)
        top_level = args.command == "repl"
        with contextlib.nullcontext() if top_level else terminate_as_interrupt():
            return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:
        return interrupted(label, exc)
    except BrokenPipeError:
        silence_stdout()
        return exitcodes.BROKEN_PIPE
    except Exception as exc:
        return _failure(label, exc, debug)


def _failure(label: str, exc: Exception, debug: bool) -> int:
    """An exception no command caught: halt/0,1 run by the user's goal or kb
    (its status, as swipl exits), the memory budget reached (exit 2, saying
    how to raise it), bad input (a RecallError, exit 2) or a bug (one line,
    exit 70; the traceback too with --debug or -v)."""
    from recall.lang.errors import Halt, RecallError
    from recall.lang.memory import exceeded_message, out_of_memory
    if out_of_memory(exc):                  # a search or a program reached the budget (--memory)
        _say(f"{label}: {exceeded_message()}")
        return exitcodes.USAGE
    if isinstance(exc, Halt):
        try:
            sys.stdout.flush()
        except (OSError, ValueError):
            pass
        return exc.code
    if isinstance(exc, RecallError):
        message = str(exc).strip().splitlines() or [type(exc).__name__]
        _say(f"{label}: {message[0]}" + "".join(f"\n    {line}" for line in message[1:]))
        return exitcodes.USAGE
    if debug:
        try:
            import traceback
            traceback.print_exc()
        except OSError:
            pass
    _say(f"{label}: internal error: {type(exc).__name__}: {_one_line(exc)}"
         + ("" if debug else " (run with --debug for the traceback)"))
    return exitcodes.INTERNAL


def _say(line: str) -> None:
    try:
        print(line, file=sys.stderr)
    except (OSError, ValueError):           # stderr is gone too
        pass


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text if len(text) <= 300 else text[:297] + "..."


if __name__ == "__main__":
    sys.exit(main())
