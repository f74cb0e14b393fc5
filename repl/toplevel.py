"""The interactive top level: a Prolog-like REPL on prompt-toolkit.

It behaves like SWI-Prolog 9's top level:

- the prompt is `?- `; a query may span lines (continuation prompt `|    `)
  and ends at a terminating `.` (or, as a syntax error, at the end of a line
  that leaves a quote open: lang/clause_text.py);
- an answer prints as bindings (`X = a,\\nY = b`) or `true`; when the query
  may have more answers the top level waits: `;` (or space, `n`, `r`) asks for
  the next one, Enter (or `.`, `c`, `a`) stops; `false.` when there are no
  (more) answers;
- errors print as `ERROR: ...` on standard error, without a traceback, and
  the session goes on; warnings go to standard error too;
- Ctrl-C stops a running query and returns to the prompt; Ctrl-D leaves.

When standard input is not a terminal (`recall < queries.pl`) it reads
queries from it and prints each query's *first* answer with no prompt, as
SWI-Prolog does: `X = 1.` when that answer was the only one, `X = 1 .` when
more may follow (what SWI shows when you press Enter), `false.` when there
is none, each followed by an empty line. `halt.` ends the script with its
exit code; the end of the input ends it with 0.
"""
from __future__ import annotations

import io
import json
import os
import select
import sys
import traceback
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TextIO

from recall.lang import Halt, InferenceLimitExceeded, Interrupted, PrologError, PrologSyntaxError, RecallError
from recall.lang.clause_text import BLANK, COMPLETE, ClauseScanner, text_state
from recall.lang.reader import FrameText, read_items
from recall.lang.terms import Struct, Var, deref, variables_of

from .answers import answer_bindings, format_answer, term_text
from .commands import install_providers

DEFAULT_INFERENCE_LIMIT = 10_000_000      # per query; 0 = no limit

ACTION_HELP = """\
Actions:
; (n, r, space): redo (next answer)    . (c, a, Enter): stop
h (?):           this help
"""

REDO_KEYS = {";", " ", "n", "r"}
STOP_KEYS = {".", "c", "a", "c-m", "c-j", "enter", "c-c", "c-d"}


class TrackedOutput:
    """A text stream that remembers whether the last thing written ended a
    line, so an answer after `write(foo)` starts on a fresh line (as SWI),
    and whether its reader has gone (a broken pipe): then every later write
    raises BrokenPipeError too, whoever catches the first one."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.at_line_start = True
        self.broken = False

    def write(self, text: str) -> int:
        if self.broken:
            raise BrokenPipeError("standard output is closed")
        if text:
            self.at_line_start = text.endswith("\n")
            try:
                self.stream.write(text)
            except BrokenPipeError:
                self.broken = True
                raise
        return len(text)

    def flush(self) -> None:
        if self.broken:
            return
        try:
            self.stream.flush()
        except BrokenPipeError:
            self.broken = True
        except (OSError, ValueError):
            pass

    def isatty(self) -> bool:
        try:
            return self.stream.isatty()
        except (AttributeError, ValueError):
            return False

    def fresh_line(self) -> None:
        if not self.at_line_start:
            self.write("\n")

    def __getattr__(self, name: str) -> Any:
        return getattr(self.stream, name)


def history_path() -> Path:
    """`$XDG_DATA_HOME/recall/history` (default `~/.local/share/recall/history`)."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "recall" / "history"


def _default_history() -> Any:
    from prompt_toolkit.history import FileHistory, InMemoryHistory
    path = history_path()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.touch(exist_ok=True)
        return FileHistory(str(path))
    except OSError:
        return InMemoryHistory()


def deterministic(engine: Any) -> bool:
    """Whether the answer just produced left no alternative behind (SWI prints
    `X = 1.` then, and does not wait for `;`); the engine records it at each answer."""
    return bool(getattr(engine, "deterministic", False))


class TopLevel:
    """One top-level session over an engine.

    `out` gets answers and what the program writes (engine.out); `err` gets
    errors and warnings. `pt_input`/`pt_output` are prompt-toolkit's input
    and output (a pipe input and DummyOutput in tests)."""

    def __init__(self, engine: Any, *, out: TextIO | None = None, err: TextIO | None = None,
                 interactive: bool = True, pt_input: Any = None, pt_output: Any = None,
                 history: Any = None, inference_limit: int = DEFAULT_INFERENCE_LIMIT,
                 rich_output: bool | None = None, providers: list[Any] | None = None,
                 banner: bool = True, json_output: bool = False, debug: bool = False) -> None:
        self.e = engine
        self.out = out if isinstance(out, TrackedOutput) else TrackedOutput(out or sys.stdout)
        self.err = err or sys.stderr
        self.interactive = interactive
        self.pt_input = pt_input
        self.pt_output = pt_output
        self.history = history
        self.limit = inference_limit
        self.rich_output = (interactive and self.out.isatty()) if rich_output is None else rich_output
        self.banner = banner
        self.json_output = json_output
        self.debug = debug or bool(os.environ.get("RECALL_DEBUG"))    # tracebacks of internal errors
        self.captured: io.StringIO | None = None     # a --json query's own output
        self.help_lines: list[str] = []
        self._session: Any = None
        self._submitted: tuple[str, str] | None = None    # the text Enter submitted, and its state
        engine.out = self.out
        engine.warn = self.warn
        for w in install_providers(engine, self, providers):
            self.warn(w)

    # -- messages -------------------------------------------------------------
    def add_help(self, line: str) -> None:
        """A line for the `help.` text (command providers use it)."""
        self.help_lines.append(line)

    def warn(self, message: str) -> None:
        self.out.flush()
        self._to_err(message.rstrip("\n") + "\n")

    def error(self, message: str) -> None:
        self.out.flush()
        self._to_err("".join(f"ERROR: {line}\n" for line in message.rstrip("\n").split("\n")))

    def _to_err(self, text: str) -> None:
        try:
            self.err.write(text)
            self.err.flush()
        except (OSError, ValueError):       # stderr gone too: nothing left to tell
            pass

    def report(self, exc: BaseException) -> str:
        """An error that ended a query (or a consult), said without a traceback;
        returns what was said. Once the output pipe is broken there is no one
        to tell: the session ends."""
        if self.out.broken:
            raise BrokenPipeError("standard output is closed")
        self.out.fresh_line()
        if isinstance(exc, PrologSyntaxError):
            message = exc.format()
        elif isinstance(exc, InferenceLimitExceeded):
            limit = self.limit or exc.limit
            message = (f"inference limit of {limit:,} exceeded; the query was stopped "
                       f"(raise it with --limit N, 0 = none, or set_inference_limit/1)")
        elif isinstance(exc, (Interrupted, KeyboardInterrupt)):
            message = "% Execution Aborted (interrupted by Ctrl-C)"
            # On a terminal the ^C echo leaves the cursor mid-line.
            self.warn(("\n" if self.interactive and self.out.isatty() else "") + message)
            return message
        elif isinstance(exc, (PrologError, RecallError)):
            message = str(exc)
        else:
            detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
            message = f"internal error: {detail}"
        self.error(message)
        if not isinstance(exc, (PrologError, RecallError)) and self.debug:
            try:
                traceback.print_exception(exc, file=self.err)
            except OSError:
                pass
        return message

    def emit_json(self, query: str | None, *, source: str | None = None, bindings: dict | None = None,
                  more: bool = False, error: str | None = None) -> None:
        """One line of --json output: a query's first answer, its failure, or its error."""
        record: dict[str, Any] = {"query": query}
        if source is not None:
            record["source"] = source
        record["solved"] = bindings is not None
        if bindings is not None:
            record["bindings"] = bindings
            record["more"] = more
        if error is not None:
            record["error"] = error
        if self.captured is not None and self.captured.getvalue():
            record["output"] = self.captured.getvalue()
        self.captured = None
        self.out.write(json.dumps(record, ensure_ascii=False) + "\n")

    # -- consulting -------------------------------------------------------------
    def consult(self, path: str) -> bool:
        """Consult a file at start-up; errors are reported, not raised."""
        try:
            self.e.consult_file(path)
            from recall.lang.consult import _directive, run_initialization
            for g, src, line, _when in run_initialization(self.e):
                _directive(self.e, g, src, line)
            return True
        except Halt:
            raise
        except (RecallError, KeyboardInterrupt) as exc:
            self.report(exc)
            return False

    # -- one query --------------------------------------------------------------
    def execute(self, text: str, source: str = "<query>", line_offset: int = 0,
                blank: bool | None = None) -> None:
        """Read and run the queries in `text` (usually one). Raises Halt.
        `blank`: whether `text` is only layout and comments, when the
        caller's scan of it already knows (else it is scanned here)."""
        if blank is None:
            blank = text_state(text) == BLANK
        if blank:
            return
        where = f"{source}:{line_offset + 1}"
        try:
            items = read_items(text, source, self.e.ops, self.e.flags)
        except PrologSyntaxError as exc:
            if line_offset:
                exc = PrologSyntaxError(exc.message, exc.source, exc.line + line_offset, exc.column,
                                        exc.text_line, exc.expected)
            self._failed(None, where, exc)
            return
        except (RecallError, KeyboardInterrupt) as exc:
            self._failed(None, where, exc)
            return
        except Exception as exc:            # a bug in the reader: say it, keep the session
            self._failed(None, where, exc)
            return
        for item in items:
            if isinstance(item, FrameText):
                message = (f"{source}:{item.line + line_offset}: a frame is not a query; "
                           f"put it in a file and consult it, or use new_frame/1 and new_slot/3")
                self.error(message)
                if self.json_output:
                    self.emit_json(None, source=where, error=message)
                continue
            goal = deref(item.term)
            if type(goal) is Struct and goal.name in ("?-", ":-") and len(goal.args) == 1:
                goal = goal.args[0]
            self.run_query(goal, item.varnames)

    def _failed(self, query: str | None, where: str | None, exc: BaseException) -> None:
        message = self.report(exc)
        if self.json_output:
            self.emit_json(query, source=where, error=message)

    def run_query(self, goal: Any, varnames: dict[str, Any]) -> None:
        e = self.e
        if self.limit is not None:
            e.inference_limit = self.limit
        armed = e.inference_limit
        show_anon = str(e.flags.get("toplevel_print_anon", "false")) == "true"
        query = self._query_text(goal, varnames) if self.json_output else None
        if self.json_output:                # what the query writes goes into its record
            self.captured = io.StringIO()
            e.out = TrackedOutput(self.captured)
        run = e.run(goal)
        try:
            while True:
                try:
                    next(run)
                except StopIteration:
                    self.out.fresh_line()
                    if self.json_output:
                        self.emit_json(query)
                    else:
                        self.out.write("false.\n\n")
                    return
                det = deterministic(self.e)
                if self.json_output:
                    self.out.fresh_line()
                    self.emit_json(query, bindings=answer_bindings(varnames, e.ops, show_anon), more=not det)
                    return
                text = format_answer(varnames, e.ops, show_anon)
                self.out.fresh_line()
                if det:
                    self.out.write(text + ".\n\n")
                    return
                if not self.interactive:
                    self.out.write(text + " .\n\n")
                    return
                self.out.write(text + " ")
                self.out.flush()
                if self.read_action(text) == "redo":
                    self.out.write(";\n")
                    continue
                self.out.write(".\n\n")
                return
        except (Halt, BrokenPipeError):
            raise
        except (RecallError, KeyboardInterrupt) as exc:
            self._failed(query, None, exc)
        except Exception as exc:          # a bug in a builtin: say it, keep the session
            self._failed(query, None, exc)
        finally:
            try:
                run.close()
            except Exception:
                pass
            if e.inference_limit != armed:      # set_inference_limit/1 in the query
                self.limit = e.inference_limit
            e.out = self.out
            self.out.flush()

    def _query_text(self, goal: Any, varnames: dict[str, Any]) -> str:
        names = {id(deref(v)): n for n, v in varnames.items() if type(deref(v)) is Var}
        for v in variables_of(goal):
            names.setdefault(id(v), "_")
        try:
            return term_text(goal, self.e.ops, names)
        except Exception:                   # a term the writer cannot print (say, cyclic)
            return "?"

    # -- the answer prompt ------------------------------------------------------
    def read_action(self, answer: str) -> str:
        """One key after an answer: "redo" or "stop"."""
        while True:
            key = self._read_key()
            if key in REDO_KEYS:
                return "redo"
            if key is None or key in STOP_KEYS:
                return "stop"
            if key in ("h", "?"):
                self.out.write("\n" + ACTION_HELP + "\n" + answer + " ")
            else:
                shown = key if len(key) == 1 else f"<{key}>"
                self.out.write(f"Unknown action: {shown} (h for help)\nAction? ")
            self.out.flush()

    def _read_key(self) -> str | None:
        """The next key press from prompt-toolkit's input (None at end of input);
        keys read past it are kept as type-ahead for the next prompt."""
        from prompt_toolkit.input.typeahead import get_typeahead, store_typeahead
        from prompt_toolkit.keys import Keys
        inp = self._input()
        keys = list(get_typeahead(inp))
        with inp.raw_mode():
            while not keys:
                if inp.closed:
                    return None
                try:
                    select.select([inp.fileno()], [], [])
                except (OSError, ValueError):
                    return None
                keys = list(inp.read_keys()) + list(inp.flush_keys())
                if not keys and inp.closed:
                    return None
        first, rest = keys[0], keys[1:]
        if rest:
            store_typeahead(inp, rest)
        key = first.key
        return key.value if isinstance(key, Keys) else str(key)

    # -- the loops --------------------------------------------------------------
    def _input(self) -> Any:
        if self.pt_input is None:
            from prompt_toolkit.input import create_input
            self.pt_input = create_input()
        return self.pt_input

    def session(self) -> Any:
        if self._session is not None:
            return self._session
        from prompt_toolkit import PromptSession
        from prompt_toolkit.key_binding import KeyBindings

        from .completion import RecallCompleter, prolog_lexer

        bindings = KeyBindings()

        def accept_or_newline(event: Any) -> None:
            buf = event.current_buffer
            state = buf.complete_state
            if state is not None and state.current_completion is not None:
                buf.apply_completion(state.current_completion)
                return
            reading = text_state(buf.text)
            if reading == COMPLETE or reading == BLANK:
                self._submitted = (buf.text, reading)
                buf.validate_and_handle()
            else:
                buf.insert_text("\n")

        bindings.add("enter")(accept_or_newline)
        bindings.add("c-j")(accept_or_newline)

        self._session = PromptSession(
            "?- ", multiline=True, prompt_continuation="|    ", key_bindings=bindings,
            lexer=prolog_lexer(), completer=RecallCompleter(self.e), complete_while_typing=False,
            history=self.history if self.history is not None else _default_history(),
            input=self._input(), output=self.pt_output, enable_history_search=False)
        return self._session

    def run_interactive(self) -> int:
        if self.banner:
            self.out.write("recall top level -- queries end with '.'; help. for help, "
                           "Ctrl-D to leave.\n\n")
            self.out.flush()
        session = self.session()
        while True:
            try:
                text = session.prompt()
            except KeyboardInterrupt:
                continue
            except EOFError:
                self.out.fresh_line()
                self.out.flush()
                return 0
            known = self._submitted[1] == BLANK if self._submitted and self._submitted[0] == text else None
            self._submitted = None
            try:
                self.execute(text, blank=known)
            except Halt as h:
                return h.code
            except KeyboardInterrupt as exc:     # between the engine and the prompt
                self.report(exc)

    def run_script(self, lines: Iterable[str | bytes], source: str = "stdin") -> int:
        """Queries from a non-terminal input; first answer of each, no prompts.
        Lines may be bytes (standard input's buffer): each is decoded as
        UTF-8, and a clause with bytes that are not is reported and skipped.
        Ends at the end of the input, at halt/0,1 (its code), or quietly
        when the output pipe is closed (BrokenPipeError for the caller)."""
        pending = ""                    # the lines of the clauses being read
        bad: str | None = None          # the first undecodable byte of the clause being read
        scanner = ClauseScanner()
        start = 1
        line_no = 0
        offset = 0                      # bytes read so far, for messages
        try:
            for raw in _read_lines(lines, source):
                line_no += 1
                if isinstance(raw, bytes):
                    if line_no == 1 and raw.startswith(b"\xef\xbb\xbf"):
                        raw, offset = raw[3:], 3
                    line, problem = _decode_line(raw, offset)
                    offset += len(raw)
                    bad = bad or (problem and f"{source}:{line_no}: {problem}")
                else:
                    line = raw
                first = not pending
                pending += line
                state = scanner.state(pending)
                if state == BLANK and first:        # a blank line between clauses
                    pending, scanner = "", ClauseScanner()
                    start = line_no + 1
                    bad = None
                elif state == COMPLETE:
                    text, pending, scanner = pending, "", ClauseScanner()
                    self._clause(text, source, start - 1, bad)
                    bad = None
                    start = line_no + 1
            if pending and scanner.state(pending, at_eof=True) != BLANK:
                self._clause(pending, source, start - 1, bad)
        except Halt as h:
            return h.code
        finally:
            self.out.flush()
        return 0

    def _clause(self, text: str, source: str, line_offset: int, bad: str | None) -> None:
        if bad is not None:
            message = f"{bad}; the query was skipped"
            self.error(message)
            if self.json_output:
                self.emit_json(None, source=f"{source}:{line_offset + 1}", error=message)
        else:
            self.execute(text, source, line_offset, blank=False)
        if self.out.broken:
            raise BrokenPipeError("standard output is closed")

    def run(self, stdin: TextIO | None = None) -> int:
        if self.interactive:
            return self.run_interactive()
        stdin = stdin if stdin is not None else sys.stdin
        if stdin is None:                   # closed standard input: the end of the input
            return 0
        return self.run_script(getattr(stdin, "buffer", stdin))


class InputReadError(RecallError):
    """Standard input (or a query file) could not be read."""


def _read_lines(lines: Iterable[str | bytes], source: str) -> Iterable[str | bytes]:
    """The lines, with a read failure (a directory as stdin, an I/O error)
    turned into an InputReadError naming the source."""
    it = iter(lines)
    while True:
        try:
            line = next(it)
        except StopIteration:
            return
        except (OSError, ValueError) as exc:
            reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
            raise InputReadError(f"cannot read {source}: {reason}") from None
        yield line


def _decode_line(raw: bytes, offset: int) -> tuple[str, str | None]:
    """A line as text, and what is wrong with it when it is not UTF-8."""
    try:
        return raw.decode("utf-8"), None
    except UnicodeDecodeError as exc:
        byte = raw[exc.start]
        return (raw.decode("utf-8", "replace"),
                f"not UTF-8 text: byte 0x{byte:02x} at offset {offset + exc.start} "
                f"(column {len(raw[:exc.start].decode('utf-8', 'replace')) + 1})")
