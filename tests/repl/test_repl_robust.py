"""The piped top level under faults: a reader that goes away, undecodable
bytes, clauses that never end; and the clause scanner that reads each line
once."""
from __future__ import annotations

import io

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang import Engine, RecallError, clause_text
from recall.lang.clause_text import COMPLETE, ClauseScanner, clause_complete
from recall.repl.toplevel import TopLevel


class ClosingPipe(io.StringIO):
    """An output whose reader leaves after `keep` writes."""

    def __init__(self, keep: int) -> None:
        super().__init__()
        self.keep = keep

    def write(self, text: str) -> int:
        if self.keep <= 0:
            raise BrokenPipeError(32, "Broken pipe")
        self.keep -= 1
        return super().write(text)


def _top(out, engine=None, **kw):
    err = io.StringIO()
    return TopLevel(engine or Engine(), out=out, err=err, interactive=False, **kw), err


def test_a_broken_output_ends_the_session_without_an_error_per_query():
    top, err = _top(ClosingPipe(keep=2))
    with pytest.raises(BrokenPipeError):
        top.run_script(io.StringIO("".join(f"X = {i}.\n" for i in range(1000))))
    assert err.getvalue() == ""


def test_a_broken_pipe_turned_into_an_error_by_a_builtin_still_ends_the_session():
    e = Engine()

    @e.det("shout", 0)
    def _shout(engine, args):
        try:
            engine.out.write("hello\n")
        except BrokenPipeError:
            raise RecallError("write/1: the stream is closed") from None
        return True

    top, err = _top(ClosingPipe(keep=0), engine=e)
    with pytest.raises(BrokenPipeError):
        top.run_script(io.StringIO("shout.\nshout.\nshout.\n"))
    assert err.getvalue() == ""


def test_bytes_that_are_not_utf8_skip_their_clause_only():
    out = io.StringIO()
    top, err = _top(out)
    lines = [b"X = 1.\n", b"Y = 'caf\xe9',\n", b"  Z = 2.\n", b"W = 3.\n"]
    assert top.run_script(iter(lines)) == 0
    assert out.getvalue() == "X = 1.\n\nW = 3.\n\n"
    assert err.getvalue() == ("ERROR: stdin:2: not UTF-8 text: byte 0xe9 at offset 15 (column 9); "
                              "the query was skipped\n")


def test_json_mode_reports_every_clause_and_captures_output():
    out = io.StringIO()
    top, err = _top(out, json_output=True)
    top.run_script(io.StringIO("format(\"~w~n\", [hi]), X = 1.\nbad(.\nthrow(oops).\n"))
    lines = out.getvalue().splitlines()
    import json
    rows = [json.loads(line) for line in lines]
    assert rows[0]["bindings"] == {"X": "1"} and rows[0]["output"] == "hi\n"
    assert rows[1]["source"] == "stdin:2" and "syntax error" in rows[1]["error"]
    assert rows[2]["solved"] is False and "oops" in rows[2]["error"]
    assert "oops" in err.getvalue()             # the human reading stderr is told too


def test_a_reader_crash_is_reported_and_the_session_goes_on(monkeypatch):
    from recall.repl import toplevel

    def broken_reader(text, *args, **kwargs):
        if "boom" in text:
            raise RecursionError("maximum recursion depth exceeded")
        return real(text, *args, **kwargs)
    real = toplevel.read_items
    monkeypatch.setattr(toplevel, "read_items", broken_reader)
    out = io.StringIO()
    top, err = _top(out)
    top.run_script(io.StringIO("boom.\nX = 1.\n"))
    assert out.getvalue() == "X = 1.\n\n"
    assert "internal error: RecursionError" in err.getvalue()


# -- the clause scanner ------------------------------------------------------------------

PIECES = st.sampled_from(["a", "X", "'q.", "'", "\"s.\"", "0'.", "0'", "/*", "*/", "% c", ".", ". ",
                          "1.5", "f(", ")", ",", "\n", " ", "..", "=..", "\\", "`", "\"", "''"])


@settings(max_examples=300, deadline=None)
@given(st.lists(PIECES, max_size=40))
def test_feeding_lines_agrees_with_scanning_the_whole_text(pieces):
    text = "".join(pieces)
    lines = text.splitlines(keepends=True)
    scanner = ClauseScanner()
    since = ""
    for line in lines:
        since += line
        state = scanner.state(since)
        assert state == ClauseScanner().state(since), (since, line)
        if line.endswith("\n"):
            assert (state == COMPLETE) == clause_complete(since), (since, line)
        if state == COMPLETE:
            since, scanner = "", ClauseScanner()


def test_each_line_is_scanned_once(monkeypatch):
    seen = []
    real = clause_text.ClauseScanner.scan

    def counting(self, text, at_eof):
        start = self.pos
        end = real(self, text, at_eof)
        seen.append((len(text) if end is None else end) - start)
        return end
    monkeypatch.setattr(clause_text.ClauseScanner, "scan", counting)
    text = "p(\n" + "a,\n" * 5000 + "a).\n"
    top, _err = _top(io.StringIO())
    top.run_script(io.StringIO(text))
    assert sum(seen) == len(text)
