"""Piped (non-interactive) use, consulting, the `recall repl` command."""
from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from recall.lang import Engine
from recall.repl import cmd_repl
from tests.repl.repl_support import drive, script

ROOT = Path(__file__).resolve().parents[2]

BAD_FILE = """\
good_fact(1).
good_fact(2).
bad(X) :- X = f(a b).
later_fact(3).
"""


# -- consult -------------------------------------------------------------------


@pytest.mark.parametrize("command", ["consult('{path}').", "['{path}']."])
def test_consult_of_a_file_with_a_syntax_error_loads_nothing(tmp_path, command):
    path = tmp_path / "bad.pl"
    path.write_text(BAD_FILE)
    s = drive(command.format(path=path) + "\rgood_fact(X).\rlater_fact(X).\r")
    first = s.err.splitlines()[0]
    assert first.startswith(f"ERROR: {path}:3:") or f"{path}:3:" in first, s.err
    assert "syntax error" in s.err
    assert "    bad(X) :- X = f(a b)." in s.err          # the line ...
    assert any(line.rstrip().endswith("^") for line in s.err.splitlines())   # ... and a caret
    assert "Unknown procedure: good_fact/1" in s.err       # nothing was loaded
    assert "Unknown procedure: later_fact/1" in s.err
    assert "Traceback" not in s.err


def test_consult_of_a_good_file_then_query(tmp_path):
    path = tmp_path / "good.pl"
    path.write_text("colour(red). colour(green).\n")
    s = drive(f"consult('{path}').\rcolour(X).\r;")
    assert s.out == "true.\n\nX = red ;\nX = green.\n\n"


def test_consult_of_a_missing_file_is_an_error(tmp_path):
    s = drive(f"consult('{tmp_path}/nope').\rtrue.\r")
    assert "ERROR:" in s.err and "nope" in s.err
    assert s.out.endswith("true.\n\n")


def test_files_given_on_the_command_line_are_consulted(tmp_path):
    good = tmp_path / "good.pl"
    good.write_text("answer(42).\n")
    bad = tmp_path / "bad.pl"
    bad.write_text(BAD_FILE)
    args = cmd_repl.parse_args(["--no-kb", str(good), str(bad)])
    out, err = io.StringIO(), io.StringIO()
    rc = cmd_repl.run(args, stdin=io.StringIO("answer(X).\ngood_fact(X).\n"), stdout=out,
                      stderr=err, interactive=False)
    assert rc == 0
    assert out.getvalue() == "X = 42.\n\n"
    assert f"{bad}:3:" in err.getvalue()
    assert "Unknown procedure: good_fact/1" in err.getvalue()


# -- scripted mode -------------------------------------------------------------

QUERIES = """\
% a comment line
X = 1.
member(X, [a, b]).
fail.
foo.
X = f(Y,
      Z), Z = 2.
X = .
Y = after_error.
"""


def test_piped_mode_prints_the_first_answer_of_each_query_without_prompts():
    s = script(QUERIES)
    assert s.rc == 0
    assert s.out == ("X = 1.\n\n"
                     "X = a .\n\n"
                     "false.\n\n"
                     "X = f(Y, 2),\nZ = 2.\n\n"
                     "Y = after_error.\n\n")
    assert "?-" not in s.out
    assert "ERROR: Unknown procedure: foo/0" in s.err
    # Syntax errors say where, counting lines of the whole input.
    assert "ERROR: stdin:8:" in s.err


def test_piped_mode_halt_sets_the_exit_code_and_stops():
    s = script("X = 1.\nhalt(4).\nY = 2.\n")
    assert s.rc == 4
    assert s.out == "X = 1.\n\n"


def test_piped_mode_incomplete_last_query_is_a_syntax_error():
    s = script("X = 1.\nY = 2")
    assert s.out == "X = 1.\n\n"
    assert "ERROR: stdin:2:" in s.err and "end of file" in s.err


def test_piped_mode_multi_line_strings_and_comments():
    s = script("X = 'a. b', % not the end.\n  Y = 0'. .\n/* done. */\n")
    assert s.out == "X = 'a. b',\nY = 46.\n\n"


def test_piped_mode_a_stray_quote_costs_its_own_line_only():
    """The same rule as read/1 (lang/clause_text.py): the open quote ends
    its clause at the line end, and the next line is a new query."""
    s = script("X = 'a.\nY = 1.\nZ = 2.\n")
    assert s.out == "Y = 1.\n\nZ = 2.\n\n"
    assert s.err.count("unterminated quoted text") == 1 and s.err.startswith("ERROR: stdin:1:5:")


def test_piped_mode_quoted_text_does_not_span_lines():
    s = script("X = 'abc\ndef'.\nY = 1.\nW = 'ab\\\ncd'.\n")
    assert s.out == "Y = 1.\n\nW = abcd.\n\n"
    assert s.err.count("unterminated quoted text") == 2         # line 1, and the quote line 2 opens
    assert "ERROR: stdin:1:5:" in s.err and "ERROR: stdin:2:4:" in s.err


def _run_subprocess(args: list[str], stdin: str, env_extra: dict | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    env.update(env_extra or {})
    return subprocess.run([sys.executable, *args], input=stdin, capture_output=True, text=True,
                          cwd=ROOT, env=env, timeout=120)


def test_recall_repl_reads_queries_from_a_pipe():
    p = _run_subprocess(["-m", "recall.repl.cmd_repl", "--no-kb"], "X = 1 ; X = 2.\natom_length(abc, N).\nnope.\n")
    assert p.returncode == 0, p.stderr
    assert p.stdout == "X = 1 .\n\nN = 3.\n\n"
    assert "ERROR: Unknown procedure: nope/0" in p.stderr


def test_recall_cli_repl_subcommand_when_wired():
    from recall.repl import cli
    if "recall.repl.cmd_repl" not in cli.COMMANDS:
        pytest.skip("recall.repl.cmd_repl is not in recall.repl.cli.COMMANDS")
    p = _run_subprocess(["-m", "recall.repl.cli", "repl", "--no-kb"], "X = 1.\nhalt(2).\n")
    assert p.returncode == 2, p.stderr
    assert p.stdout == "X = 1.\n\n"


def test_limit_option(tmp_path):
    loop = tmp_path / "loop.pl"
    loop.write_text("loop :- loop.\n")
    p = _run_subprocess(["-m", "recall.repl.cmd_repl", "--no-kb", "--limit", "1000", str(loop)], "loop.\nX = 1.\n")
    assert "inference limit of 1,000 exceeded" in p.stderr
    assert p.stdout == "X = 1.\n\n"


def test_default_limit_is_sane():
    args = cmd_repl.parse_args([])
    assert args.limit == 10_000_000
    assert cmd_repl.parse_args(["--limit", "0"]).limit == 0


# -- the shipped kb ------------------------------------------------------------


def test_repl_loads_the_shipped_kb_unless_no_kb(monkeypatch):
    from recall import kb
    calls = []
    monkeypatch.setattr(kb, "default_kb_files", lambda: calls.append(1) or [], raising=False)
    out, err = io.StringIO(), io.StringIO()
    top = cmd_repl.make_toplevel(cmd_repl.parse_args([]), stdin=io.StringIO(""), stdout=out,
                                 stderr=err, interactive=False)
    assert calls == [1]
    calls.clear()
    cmd_repl.make_toplevel(cmd_repl.parse_args(["--no-kb"]), stdin=io.StringIO(""), stdout=out,
                           stderr=err, interactive=False)
    assert calls == []
    assert top.e is not None


def test_history_lives_under_xdg_data_home(tmp_path, monkeypatch):
    from recall.repl import toplevel
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert toplevel.history_path() == tmp_path / "recall" / "history"
    s = drive("X = 1.\r", history=None)
    assert s.out == "X = 1.\n\n"
    assert "X = 1." in (tmp_path / "recall" / "history").read_text()
    # The next session sees it.
    s2 = drive("true.\r", history=None)
    assert "X = 1." in s2.top.session().history.get_strings()


def test_engine_output_goes_to_the_toplevel_stream():
    e = Engine()
    s = script("format(\"~w-~w~n\", [a, b]).\n", engine=e)
    assert s.out == "a-b\ntrue.\n\n"


def test_toplevel_print_anon_flag_shows_underscore_variables():
    s = script("_X = 1, Y = 2.\nset_prolog_flag(toplevel_print_anon, true).\n_X = 1, Y = 2.\n")
    assert s.out == "Y = 2.\n\ntrue.\n\n_X = 1,\nY = 2.\n\n"


def test_run_default_is_the_top_level_with_the_kb(monkeypatch):
    from recall import kb
    loaded = []
    monkeypatch.setattr(kb, "default_kb_files", lambda: loaded.append(1) or [], raising=False)
    monkeypatch.setattr(sys, "stdin", io.StringIO("X = 1.\nhalt(5).\n"))
    out = io.StringIO()
    monkeypatch.setattr(sys, "stdout", out)
    assert cmd_repl.run_default() == 5
    assert loaded == [1]
    assert out.getvalue() == "X = 1.\n\n"


def test_halt_with_a_status_out_of_range_exits_with_its_low_byte(monkeypatch):
    """halt(-1) ends the process with 255, as the OS and SWI-Prolog give it:
    the top level returns that code itself, not -1 (found by the CLI fuzzer)."""
    for status, code in (("-1", 255), ("256", 0), ("1000", 232)):
        monkeypatch.setattr(sys, "stdin", io.StringIO(f"halt({status}).\n"))
        monkeypatch.setattr(sys, "stdout", io.StringIO())
        assert cmd_repl.run_default() == code
