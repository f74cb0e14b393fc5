"""Prolog streams: the stream table of an engine, its aliases and the
current input and output.

A stream term is `'$stream'(N)`. The three standard streams are looked up
each time they are used, so whoever replaces `engine.out` (the top level, a
test) or `sys.stdin`/`sys.stderr` is followed: `user_output` writes to
`engine.out`, `user_error` to `sys.stderr`, `user_input` reads
`engine.input` when set, else `sys.stdin` (a closed standard input reads as
empty). Text input is buffered here, one line at a time from a terminal or
pipe, so a term that ends mid-line leaves the rest of the line for the next
read. Positions (character count, line, line position) are kept for both
directions.
"""
from __future__ import annotations

import io
import sys
from collections.abc import Callable
from typing import Any

from .iso_errors import domain_error, existence_error, instantiation_error, permission_error
from .terms import Atom, Struct, Var, deref

STREAM = "$stream"


class Stream:
    """One open stream. Exactly one of `file` (opened here) and `target` (a
    function giving the current Python file of a standard stream) is set."""

    def __init__(self, ident: int, mode: str, *, file: Any = None, target: Callable[[], Any] | None = None,
                 path: str | None = None, binary: bool = False, eof_action: str = "error",
                 reposition: bool = False, label: str = "") -> None:
        self.ident = ident
        self.term = Struct(STREAM, (ident,))
        self.mode = mode                 # read, write or append
        self.input = mode == "read"
        self.file = file
        self.target = target
        self.path = path
        self.binary = binary
        self.eof_action = eof_action     # error, eof_code or reset
        self.reposition = reposition
        self.label = label or path or f"stream {ident}"
        self.aliases: list[str] = []
        self.closed = False
        self.unbuffered = False          # user_error: flushed at each write
        # input: text (or bytes) read from the file and not yet consumed
        self.buf: Any = b"" if binary else ""
        self.at = 0
        self.source_done = False         # the file has nothing more to give
        self.past_end = False            # end of file has been returned once
        # positions
        self.chars = 0
        self.lines = 0                   # completed lines (line_count is lines + 1)
        self.linepos = 0

    def __repr__(self) -> str:
        return f"<stream {self.ident} {self.mode} {self.label}>"

    # -- the Python side ----------------------------------------------------
    def pyfile(self) -> Any:
        return self.file if self.target is None else self.target()

    def count(self, text: str) -> None:
        self.chars += len(text)
        nl = text.count("\n")
        if nl:
            self.lines += nl
            self.linepos = len(text) - text.rfind("\n") - 1
        else:
            self.linepos += len(text)

    # -- output -------------------------------------------------------------
    def write(self, text: str) -> None:
        if not text:
            return
        f = self.pyfile()
        if f is None:
            return
        if self.unbuffered:
            _flush_quietly(sys.stdout)     # what was written before comes first on a terminal
        f.write(text)
        self.count(text)
        if self.unbuffered:
            _flush_quietly(f)

    def write_bytes(self, data: bytes) -> None:
        self.pyfile().write(data)
        self.chars += len(data)

    def flush(self) -> None:
        _flush_quietly(self.pyfile())

    # -- input --------------------------------------------------------------
    def fill(self) -> bool:
        """Read more from the file into the buffer; False at its end."""
        if self.source_done:
            return False
        f = self.pyfile()
        if f is None:
            chunk: Any = b"" if self.binary else ""
        else:
            try:
                chunk = f.read(65536) if self.binary else f.readline()
            except (OSError, ValueError):
                chunk = b"" if self.binary else ""
        if not chunk:
            self.source_done = True
            return False
        if self.at:
            self.buf = self.buf[self.at:]
            self.at = 0
        self.buf += chunk
        return True

    def peek(self) -> Any:
        """The next character (or byte) without consuming it; None at the end."""
        while self.at >= len(self.buf):
            if not self.fill():
                return None
        return self.buf[self.at]

    def take(self, k: int = 1) -> Any:
        """Consume k buffered characters (or bytes)."""
        piece = self.buf[self.at:self.at + k]
        self.at += k
        if self.binary:
            self.chars += len(piece)
        else:
            self.count(piece)
        return piece

    def at_end(self) -> bool:
        return self.peek() is None

    def reached_end(self) -> None:
        """End of file is being returned: past the end from now on, or, for
        eof_action(reset), ready to read again (a terminal)."""
        if self.eof_action == "reset":
            self.source_done = False
            self.past_end = False
        else:
            self.past_end = True

    def check_not_past(self) -> None:
        if self.past_end and self.eof_action == "error":
            raise permission_error("input", "past_end_of_stream", self.term)

    def close(self) -> None:
        self.closed = True
        if self.file is not None:
            try:
                self.file.close()
            except OSError:
                pass


def _flush_quietly(f: Any) -> None:
    try:
        if f is not None:
            f.flush()
    except (OSError, ValueError, AttributeError):
        pass


class StreamTable:
    """The streams of one engine."""

    def __init__(self, engine: Any) -> None:
        self.engine = engine
        self.by_id: dict[int, Stream] = {}
        self.aliases: dict[str, Stream] = {}
        self.next_id = 0
        self.user_input = self._standard("read", lambda: getattr(engine, "input", None) or sys.stdin,
                                         "user_input", "reset")
        self.user_output = self._standard("append", lambda: engine.out, "user_output", "reset")
        self.user_error = self._standard("append", lambda: sys.stderr, "user_error", "reset")
        self.user_error.unbuffered = True
        self.current_input = self.user_input
        self.current_output = self.user_output

    def _standard(self, mode: str, target: Callable[[], Any], alias: str, eof_action: str) -> Stream:
        s = self.add(Stream(self.next_id, mode, target=target, eof_action=eof_action, label=alias))
        self.set_alias(s, alias)
        return s

    def add(self, stream: Stream) -> Stream:
        self.by_id[stream.ident] = stream
        self.next_id = max(self.next_id, stream.ident) + 1
        return stream

    def set_alias(self, stream: Stream, alias: str) -> None:
        old = self.aliases.get(alias)
        if old is not None and old is not stream:
            old.aliases.remove(alias)
        self.aliases[alias] = stream
        stream.aliases.append(alias)

    def is_standard(self, stream: Stream) -> bool:
        return stream in (self.user_input, self.user_output, self.user_error)

    # -- looking streams up, with the errors ISO gives ----------------------
    def find(self, t: Any) -> Stream | None:
        """The open stream `t` names (a stream term or an alias), else None."""
        t = deref(t)
        if type(t) is Atom:
            return self.aliases.get(t.name)
        if type(t) is Struct and t.name == STREAM and len(t.args) == 1:
            s = self.by_id.get(deref(t.args[0]))
            return s if s is not None and not s.closed else None
        return None

    def get(self, t: Any) -> Stream:
        """The stream `t` names: instantiation_error when unbound,
        domain_error(stream_or_alias, t) when not a stream term or an atom,
        existence_error(stream, t) when not open."""
        t = deref(t)
        if type(t) is Var:
            raise instantiation_error()
        if not (type(t) is Atom or (type(t) is Struct and t.name == STREAM and len(t.args) == 1)):
            raise domain_error("stream_or_alias", t)
        s = self.find(t)
        if s is None:
            raise existence_error("stream", t)
        return s

    def input(self, t: Any, binary: bool = False) -> Stream:
        """An input stream of the right type (text or binary)."""
        s = self.get(t)
        if not s.input:
            raise permission_error("input", "stream", deref(t))
        if s.binary != binary:
            raise permission_error("input", "binary_stream" if s.binary else "text_stream", deref(t))
        return s

    def output(self, t: Any, binary: bool = False) -> Stream:
        s = self.get(t)
        if s.input:
            raise permission_error("output", "stream", deref(t))
        if s.binary != binary:
            raise permission_error("output", "binary_stream" if s.binary else "text_stream", deref(t))
        return s

    # -- opening and closing --------------------------------------------------
    def open(self, path: str, culprit: Any, mode: str, binary: bool, eof_action: str,
             reposition: bool, encoding: str = "utf-8") -> Stream:
        pymode = {"read": "r", "write": "w", "append": "a"}[mode] + ("b" if binary else "")
        try:
            if binary:
                f = open(path, pymode)
            else:
                f = open(path, pymode, encoding=encoding, newline="")
        except FileNotFoundError:
            raise existence_error("source_sink", culprit) from None
        except (PermissionError, IsADirectoryError, NotADirectoryError):
            raise permission_error("open", "source_sink", culprit) from None
        except (OSError, ValueError, LookupError):
            raise permission_error("open", "source_sink", culprit) from None
        return self.add(Stream(self.next_id, mode, file=f, path=path, binary=binary,
                               eof_action=eof_action, reposition=reposition))

    def open_memory(self, text: str | None = None) -> Stream:
        """A stream over a string: input from `text`, or output to a buffer."""
        if text is None:
            return self.add(Stream(self.next_id, "write", file=io.StringIO(), label="memory"))
        return self.add(Stream(self.next_id, "read", file=io.StringIO(text), label="string",
                               eof_action="eof_code"))

    def close(self, stream: Stream) -> None:
        """Close a stream; a standard stream stays open (ISO 8.11.6.1)."""
        if self.is_standard(stream):
            stream.flush()
            return
        if not stream.input:
            stream.flush()
        stream.close()
        self.by_id.pop(stream.ident, None)
        for alias in stream.aliases:
            if self.aliases.get(alias) is stream:
                del self.aliases[alias]
        # An alias of a standard stream that was redirected comes back to it.
        for name, std in (("user_input", self.user_input), ("user_output", self.user_output),
                          ("user_error", self.user_error)):
            if name not in self.aliases:
                self.set_alias(std, name)
        if self.current_input is stream:
            self.current_input = self.user_input
        if self.current_output is stream:
            self.current_output = self.user_output

    def all_open(self) -> list[Stream]:
        return [s for s in self.by_id.values() if not s.closed]


def table(engine: Any) -> StreamTable:
    """The engine's stream table (made on first use)."""
    t = getattr(engine, "streams", None)
    if t is None:
        t = engine.streams = StreamTable(engine)
    return t


def output(engine: Any) -> Stream:
    """The current output stream, where write/1 and format/2 go."""
    return table(engine).current_output

