"""Errors the language reports to people: syntax errors with a location, and
Prolog exceptions (ISO error terms) raised by the engine."""
from __future__ import annotations

import signal
from typing import Any


class RecallError(Exception):
    """Base class for every error meant to be shown to a user without a traceback."""


class PrologSyntaxError(RecallError):
    def __init__(self, message: str, source: str, line: int, column: int,
                 text_line: str = "", expected: list[str] | None = None) -> None:
        self.message = message
        self.source = source
        self.line = line
        self.column = column
        self.text_line = text_line
        self.expected = expected or []
        super().__init__(self.format())

    def format(self) -> str:
        out = [f"{self.source}:{self.line}:{self.column}: syntax error: {self.message}"]
        if self.text_line:
            out.append("    " + self.text_line.rstrip("\n").expandtabs(1))
            out.append("    " + " " * max(0, self.column - 1) + "^")
        if self.expected:
            out.append("    expected: " + ", ".join(self.expected))
        return "\n".join(out)


class PrologError(RecallError):
    """A Prolog exception term thrown by throw/1 or by a builtin (ISO error(_, _))."""

    def __init__(self, term: Any) -> None:
        self.term = term
        super().__init__("uncaught exception")

    def __str__(self) -> str:
        from .errors_text import describe  # late: the writer imports terms only
        return describe(self.term)


class InferenceLimitExceeded(RecallError):
    def __init__(self, limit: int) -> None:
        self.limit = limit
        super().__init__(f"inference limit of {limit:,} exceeded; "
                         f"raise it with --limit N (or set_inference_limit/1)")


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (SIGINT), or SIGTERM (the command line's handler raises it):
    it stops the command. A KeyboardInterrupt, not a RecallError, so that no
    handler of bad input or of a failed step swallows it; `signum` says
    which signal (the exit code is 128 + signum: 130, 143)."""

    def __init__(self, signum: int = signal.SIGINT) -> None:
        self.signum = signum
        super().__init__("interrupted (Ctrl-C); the query was stopped" if signum == signal.SIGINT
                         else f"terminated ({signal.Signals(signum).name}); the query was stopped")


_pending: int | None = None     # a signal whose Interrupted may have been lost (see raise_pending)


def note_signal(signum: int) -> None:
    """Remember a SIGINT/SIGTERM the command line's handler is raising: when
    it lands inside a C callback (pymunk's, through cffi) the exception is
    printed and dropped there, and the command would run on."""
    global _pending
    _pending = signum


def clear_pending() -> None:
    global _pending
    _pending = None


def raise_pending() -> None:
    """At a safe point (after each elementary operation on the cell): raise
    the interruption a callback swallowed, once."""
    global _pending
    if _pending is not None:
        signum, _pending = _pending, None
        raise Interrupted(signum)


class Halt(Exception):
    """halt/0,1: carries the exit code; not an error."""

    def __init__(self, code: int = 0) -> None:
        self.code = code
        super().__init__(code)


class SourceReadError(RecallError):
    """A source file that cannot be read or is not UTF-8 text."""


def read_source(path: str, what: str = "file") -> str:
    """The text of a UTF-8 file (a leading BOM is dropped, as SWI does); an
    unreadable or undecodable file is a SourceReadError naming the file and,
    for bad bytes, the offset of the first one."""
    try:
        data = open(path, "rb").read()
    except IsADirectoryError:
        raise SourceReadError(f"{path}: is a directory, not a {what}") from None
    except OSError as e:
        raise SourceReadError(f"cannot read {what} {path}: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise SourceReadError(f"{path}: not UTF-8 text: byte 0x{data[e.start]:02x} at offset {e.start} "
                              f"(line {line}) cannot be decoded") from None
    return text[1:] if text.startswith("\ufeff") else text
