"""The command line's conventions: the command modules imported lazily,
help complete with the exit codes, --json everywhere, one line and a
distinct code for every failure, pipes and closed streams as Unix tools
treat them."""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from recall.lang import RecallError
from recall.repl import cli, exitcodes

RECALL = [sys.executable, "-m", "recall"]
HEAVY = ("prompt_toolkit", "rich", "pymunk", "recall.sim", "matplotlib", "PIL", "numpy")


def recall(*args, stdin=None, shell_redirect="", timeout=120, env=None):
    """`recall ARGS` as a real process (bash for redirections such as `<&-`)."""
    full_env = dict(os.environ, **(env or {}))
    if shell_redirect:
        line = " ".join(map(_quote, RECALL + list(args))) + " " + shell_redirect
        return subprocess.run(["bash", "-c", line], input=stdin, capture_output=True, timeout=timeout,
                              env=full_env)
    return subprocess.run(RECALL + list(args), input=stdin, capture_output=True, timeout=timeout, env=full_env)


def _quote(word):
    return "'" + word.replace("'", "'\\''") + "'"


# -- lazy imports ------------------------------------------------------------------

def _modules_after(argv):
    code = ("import sys, io\nfrom recall.repl.cli import main\n"
            "sys.stdout = io.StringIO()\n"
            f"main({argv!r})\n"
            "sys.stdout = sys.__stdout__\n"
            "print('\\n'.join(sorted(sys.modules)))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return set(r.stdout.split())


@pytest.mark.parametrize("argv", [
    ["query", "true"],
    ["query", "--no-kb", "X = 1"],
    ["run", os.devnull, "-g", "true"],
    ["plan", "--json", "--max-expansions", "1"],
])
def test_commands_that_need_no_terminal_ui_do_not_import_it(argv):
    loaded = _modules_after(argv)
    heavy = sorted(m for m in loaded if m.split(".")[0] in HEAVY or m.startswith("recall.sim"))
    assert heavy == []
    assert "recall.repl.toplevel" not in loaded and "recall.repl.cmd_sim" not in loaded


def test_a_query_loads_the_kb_without_the_episode_services():
    """The kb's predicates are there (failure_recovery_episode/3 among them),
    the episode store and the planners load only when a goal asks for them."""
    loaded = _modules_after(["query", "true"])
    assert "recall.repl.kb_predicates" in loaded
    assert not {"recall.kb.episodes.service", "recall.kb.episodes.store", "recall.kb.episodes.recovery", "sqlite3"} & loaded


def test_only_the_command_run_is_imported():
    loaded = _modules_after(["query", "--no-kb", "true"])
    code = "import sys, recall.repl.cmd_query\nprint('\\n'.join(sys.modules))"
    own = set(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.split())
    commands = {m for m in loaded if m.startswith("recall.repl.cmd_")}
    assert commands == {m for m in own if m.startswith("recall.repl.cmd_")}    # its own imports only
    assert "recall.repl.cmd_query" in commands and "recall.repl.cmd_sim" not in commands


def test_the_piped_top_level_does_not_import_prompt_toolkit():
    code = ("import sys, io\nsys.stdin = io.StringIO('X = 1.\\n')\n"
            "from recall.repl.cli import main\nmain(['repl', '--no-kb'])\n"
            "print([m for m in sys.modules if m.startswith('prompt_toolkit')])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.splitlines()[-1] == "[]", r.stderr


@pytest.mark.parametrize("argv, command", [
    (["query", "x"], "query"), (["-v", "plan"], "plan"), (["-vv", "-q", "--debug", "sim"], "sim"),
    (["--help"], None), ([], None), (["nosuch", "query"], None), (["-q"], None),
])
def test_the_command_is_found_without_importing_any(argv, command):
    assert cli.wanted_command(argv) == command


# -- help ------------------------------------------------------------------------

def _full_parser():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return parser, sub


def test_recall_help_lists_every_command_and_the_exit_codes():
    r = recall("--help")
    text = r.stdout.decode()
    assert r.returncode == 0
    for module in cli.COMMANDS:
        assert cli.command_name(module) in text
    for code, what in exitcodes.TABLE:
        assert f"  {code:<4}{what}" in text


def test_each_command_help_is_complete_and_lists_its_exit_codes():
    _parser, sub = _full_parser()
    for name, p in sub.choices.items():
        lazily = cli.build_parser(only=name)
        lazy_sub = next(a for a in lazily._actions if isinstance(a, argparse._SubParsersAction))
        assert lazy_sub.choices[name].format_help() == p.format_help()   # the same with lazy loading
        text = p.format_help()
        assert "exit codes:" in text, name
        for code in cli.command_codes(name):
            assert f"\n  {code:<4}" in text, (name, code)


def _json_flag(parser):
    """--json on the command, or on every one of its own subcommands."""
    nested = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if nested:
        return all(_json_flag(p) for a in nested for p in a.choices.values())
    return any("--json" in a.option_strings for a in parser._actions)


@pytest.mark.parametrize("name", [cli.command_name(m) for m in cli.COMMANDS])
def test_every_command_has_json_output(name):
    _parser, sub = _full_parser()
    assert _json_flag(sub.choices[name])


def test_exit_codes_are_distinct_and_the_table_names_them_all():
    codes = [code for code, _ in exitcodes.TABLE]
    assert len(codes) == len(set(codes))
    for name in ("OK", "FAILED", "USAGE", "NEED_DEMONSTRATION", "UNRECOVERABLE", "NO_RECOVERY",
                 "INTERNAL", "INTERRUPTED", "BROKEN_PIPE"):
        assert getattr(exitcodes, name) in codes


# -- failures: one line, a distinct code ------------------------------------------

def _fake_command(monkeypatch, behaviour):
    module = types.ModuleType("cmd_boom")

    def register(sub):
        p = sub.add_parser("boom", help="a command that fails")
        p.set_defaults(func=behaviour)
    module.register = register
    monkeypatch.setitem(sys.modules, "cmd_boom", module)
    monkeypatch.setattr(cli, "COMMANDS", cli.COMMANDS + ["cmd_boom"])


def _bug(args):
    raise KeyError("the bug")


def _bad_input(args):
    raise RecallError("kb.kb:3: what is wrong with it")


def test_an_internal_error_is_one_line_and_exit_70(monkeypatch, capsys):
    _fake_command(monkeypatch, _bug)
    assert cli.main(["boom"]) == exitcodes.INTERNAL
    err = capsys.readouterr().err
    assert err == "recall boom: internal error: KeyError: 'the bug' (run with --debug for the traceback)\n"


@pytest.mark.parametrize("flag", ["--debug", "-v"])
def test_the_traceback_is_shown_with_debug_or_verbose_and_the_code_stays_70(monkeypatch, capsys, flag):
    _fake_command(monkeypatch, _bug)
    assert cli.main([flag, "boom"]) == exitcodes.INTERNAL
    err = capsys.readouterr().err
    assert "Traceback (most recent call last)" in err and "KeyError: 'the bug'" in err
    assert err.rstrip().endswith("recall boom: internal error: KeyError: 'the bug'")


def test_a_recall_error_reaching_the_top_is_bad_input_exit_2(monkeypatch, capsys):
    _fake_command(monkeypatch, _bad_input)
    assert cli.main(["boom"]) == exitcodes.USAGE
    assert capsys.readouterr().err == "recall boom: kb.kb:3: what is wrong with it\n"


def test_usage_errors_exit_2():
    r = recall("query")
    assert r.returncode == exitcodes.USAGE and b"usage:" in r.stderr
    r = recall("nosuchcommand")
    assert r.returncode == exitcodes.USAGE and b"invalid choice" in r.stderr


def test_query_on_a_broken_store_says_so_in_one_line(tmp_path):
    store = tmp_path / "episodes.sqlite"
    store.write_bytes(os.urandom(4096))
    r = recall("query", "failure_recovery_episode(F, D, S)", env={"RECALL_STORE": str(store)})
    err = r.stderr.decode()
    assert r.returncode == exitcodes.USAGE, err
    assert err.count("\n") == 1 and str(store) in err and "not an episode store" in err, err


@pytest.mark.parametrize("goal, code", [("halt", 0), ("halt(4)", 4), ("write(hi), nl, halt(3)", 3),
                                        ("halt(-1)", 255)])
def test_halt_in_a_query_exits_with_its_status(goal, code, capsys):
    assert cli.main(["query", "--no-kb", goal]) == code
    out, err = capsys.readouterr()
    assert err == "" and out == ("hi\n" if "hi" in goal else "")


def test_halt_in_a_consulted_kb_exits_with_its_status_in_any_command(tmp_path, capsys):
    kb = tmp_path / "halts.pl"
    kb.write_text(":- halt(6).\n")
    assert cli.main(["query", "--kb", str(kb), "true"]) == 6
    assert cli.main(["plan", "--kb", str(kb), "--json"]) == 6
    assert "internal error" not in capsys.readouterr().err


# -- pipes and closed streams --------------------------------------------------------

QUERIES = "".join(f"X = {i}.\n" for i in range(20_000)).encode()


def test_a_closed_output_pipe_ends_the_top_level_quietly(tmp_path):
    queries = tmp_path / "queries.pl"
    queries.write_bytes(QUERIES)
    with open(queries, "rb") as stdin:
        p = subprocess.Popen(RECALL + ["repl", "--no-kb"], stdin=stdin, stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE)
    assert p.stdout.readline() == b"X = 0.\n"
    p.stdout.close()                        # as `| head -1` does
    err = p.stderr.read().decode()
    assert p.wait(timeout=120) == exitcodes.BROKEN_PIPE
    assert err == ""


def test_head_on_the_default_top_level_stops_it_quietly(tmp_path):
    queries = tmp_path / "queries.pl"
    queries.write_bytes(QUERIES)
    r = subprocess.run(["bash", "-c", f"{' '.join(RECALL)} < {queries} | head -1; "
                        "echo \"status ${PIPESTATUS[0]}\" >&2"], capture_output=True, timeout=120)
    assert r.stdout == b"X = 0.\n"
    assert r.stderr.decode() == f"status {exitcodes.BROKEN_PIPE}\n"


def test_a_closed_pipe_under_query_ends_quietly():
    r = subprocess.run(["bash", "-c", f"{' '.join(RECALL)} query --no-kb 'between(1, 1000000, X)' | head -2; "
                        "echo \"status ${PIPESTATUS[0]}\" >&2"], capture_output=True, timeout=120)
    assert r.stdout == b"X = 1.\nX = 2.\n"
    assert r.stderr.decode() == f"status {exitcodes.BROKEN_PIPE}\n"


@pytest.mark.parametrize("argv", [["repl", "--no-kb"], []])
def test_closed_stdin_is_the_end_of_the_input(argv):
    r = recall(*argv, shell_redirect="<&-")
    assert (r.returncode, r.stdout, r.stderr) == (0, b"", b"")


def test_closed_stdout_and_stderr_are_no_crash():
    r = recall("query", "--no-kb", "X = 1", shell_redirect=">&- 2>&-")
    assert r.returncode == 0
    r = recall("repl", "--no-kb", stdin=b"X = 1.\nnope.\n", shell_redirect=">&-")
    assert r.returncode == 0 and b"Unknown procedure" in r.stderr and b"Traceback" not in r.stderr


def test_an_input_that_fails_to_read_is_one_line_exit_2(monkeypatch, capsys):
    class Failing:
        def __iter__(self):
            yield b"X = 1.\n"
            raise OSError(5, "Input/output error")
    monkeypatch.setattr(sys, "stdin", types.SimpleNamespace(buffer=Failing(), isatty=lambda: False))
    assert cli.main(["repl", "--no-kb"]) == exitcodes.USAGE
    out, err = capsys.readouterr()
    assert out == "X = 1.\n\n"
    assert err == "recall repl: cannot read stdin: Input/output error\n"


@pytest.mark.parametrize("bad, offset", [(b"\xff\xfe", 12), ("caf\u00e9".encode("latin-1"), 15),
                                         (b"\x80abc", 12)])
def test_input_that_is_not_utf8_is_reported_by_line_and_offset_and_the_rest_runs(bad, offset):
    r = recall("repl", "--no-kb", stdin=b"X = 1.\nY = '" + bad + b"'.\nZ = 3.\n")
    assert r.returncode == 0
    assert r.stdout == b"X = 1.\n\nZ = 3.\n\n"
    err = r.stderr.decode()
    assert err.startswith("ERROR: stdin:2: not UTF-8 text: byte 0x") and f"at offset {offset} " in err, err
    assert "the query was skipped" in err


def test_a_bom_at_the_start_of_the_input_is_dropped():
    r = recall("repl", "--no-kb", stdin=b"\xef\xbb\xbfX = 1.\n")
    assert (r.returncode, r.stdout, r.stderr) == (0, b"X = 1.\n\n", b"")


def test_the_json_top_level_gives_one_object_per_query():
    r = recall("repl", "--no-kb", "--json",
               stdin=b"member(X, [a, b]).\nwrite(hi), Y = f(Z, Z, _).\nfail.\nfoo(.\nnope.\n")
    rows = [json.loads(line) for line in r.stdout.decode().splitlines()]
    assert rows[0] == {"query": "member(X, [a, b])", "solved": True, "bindings": {"X": "a"}, "more": True}
    assert rows[1] == {"query": "write(hi), Y=f(Z, Z, _)", "solved": True, "bindings": {"Y": "f(Z, Z, _A)"},
                       "more": False, "output": "hi"}
    assert rows[2] == {"query": "fail", "solved": False}
    assert rows[3]["query"] is None and rows[3]["source"] == "stdin:4" and "syntax error" in rows[3]["error"]
    assert rows[4] == {"query": "nope", "solved": False, "error": "Unknown procedure: nope/0"}
    assert len(rows) == 5


def test_a_planning_error_under_any_command_is_bad_input():
    # PlanningError is a RecallError: `recall sim --problem X` found it reaching the top as a bug
    r = recall("sim", "--problem", "nosuch")
    assert r.returncode == exitcodes.USAGE
    assert r.stderr.decode() == "recall sim: unknown problem 'nosuch' (known: cranfield, gearbox)\n"


def test_an_argument_that_is_not_utf8_comes_back_as_its_bytes_under_a_strict_locale():
    goal = b"X = 'caf\xe9'"
    r = subprocess.run([*RECALL, "query", "--no-kb", os.fsdecode(goal)], capture_output=True, timeout=60,
                       env=dict(os.environ, PYTHONIOENCODING="utf-8"))
    assert (r.returncode, r.stdout, r.stderr) == (0, b"X = 'caf\xe9'.\n", b"")


def test_a_character_the_output_encoding_lacks_is_escaped():
    r = recall("query", "--no-kb", "X = 'caf\u00e9 \u2603'", env={"PYTHONIOENCODING": "ascii"})
    assert (r.returncode, r.stdout) == (0, b"X = 'caf\\u00e9 \\u2603'.\n")


def test_quiet_keeps_the_error_and_drops_the_log_notices(tmp_path):
    from recall.kb import KB_DIR
    store = tmp_path / "episodes.sqlite"
    assert recall("learn", str(KB_DIR / "situations" / "fig4_defective_sp1.kb"), "--store", str(store)).returncode == 0
    code = (f"import sqlite3, time\nc = sqlite3.connect({str(store)!r}, isolation_level=None)\n"
            "c.execute('BEGIN IMMEDIATE')\nprint('locked', flush=True)\ntime.sleep(60)\n")
    holder = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        learn = ["learn", str(KB_DIR / "situations" / "fig4_defective_sp1.kb"), "--store", str(store)]
        env = {"RECALL_STORE_TIMEOUT": "1"}
        loud, quiet = recall(*learn, env=env), recall("-q", *learn, env=env)
    finally:
        holder.kill()
        holder.wait()
    for r in (loud, quiet):
        assert r.returncode == exitcodes.USAGE and f"locked by pid {holder.pid}" in r.stderr.decode()
    assert b"recall: WARNING: the episode store" in loud.stderr
    assert b"WARNING" not in quiet.stderr and quiet.stderr.decode().count("\n") == 1


def test_no_color_reaches_the_progress_console(monkeypatch):
    from recall.repl import progress
    monkeypatch.setenv("NO_COLOR", "1")
    assert progress.stderr_console(None).no_color
    monkeypatch.delenv("NO_COLOR")
    assert not progress.stderr_console(None).no_color


def test_a_warm_plan_reads_every_text_from_the_cache_and_never_imports_the_parser():
    """Lark is imported at the first text parsed: once the parse cache holds
    the kb's texts, `recall plan` needs no parser at all."""
    _modules_after(["plan", "--json", "--max-expansions", "1"])          # warms the cache
    loaded = _modules_after(["plan", "--json", "--max-expansions", "1"])
    assert "lark" not in loaded


NOMINAL_PLAN = str(Path(__file__).resolve().parents[1] / "sim" / "nominal_plan.json")


@pytest.mark.parametrize("argv", [["plan"], ["sim", "--plan", NOMINAL_PLAN]])
def test_piped_tables_are_not_cut_to_80_columns(argv):
    """stdout a pipe: every operation is printed whole (rich cut 34 of the
    53 plan lines of `recall plan > plan.txt` to 80 columns with an ellipsis)."""
    r = recall(*argv, env={"COLUMNS": "80"}, timeout=300)
    out = r.stdout.decode()
    assert r.returncode == 0 and "…" not in out
    assert "set_fixture_for_product(fix_1,cranfield)" in out and out.count("│") > 53 * 3
