"""`recall run` and `recall query`: output, exit codes, errors without tracebacks."""
import json
import subprocess
import sys


def recall(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          input=stdin, timeout=300)


def test_run_goal_exit_codes(tmp_path):
    prog = tmp_path / "p.pl"
    prog.write_text("main :- write(hello), nl.\nbad :- fail.\nboom :- X is 1/0, write(X).\n")
    ok = recall("run", str(prog), "-g", "main")
    assert (ok.returncode, ok.stdout) == (0, "hello\n")
    assert recall("run", str(prog), "-g", "bad").returncode == 1
    boom = recall("run", str(prog), "-g", "boom")
    assert boom.returncode == 2 and "zero_divisor" in boom.stderr and "Traceback" not in boom.stderr
    assert recall("run", str(prog), "-g", "halt(7)").returncode == 7


def test_run_initialization_main(tmp_path):
    prog = tmp_path / "m.pl"
    prog.write_text(":- initialization(main, main).\nmain :- format(\"~w~n\", [done]).\n")
    r = recall("run", str(prog))
    assert (r.returncode, r.stdout) == (0, "done\n")


def test_run_syntax_error_is_reported_not_raised(tmp_path):
    prog = tmp_path / "s.pl"
    prog.write_text("main :- write(x.\n")
    r = recall("run", str(prog), "-g", "main")
    assert r.returncode == 2
    assert f"{prog}:1:" in r.stderr and "^" in r.stderr and "Traceback" not in r.stderr
    missing = recall("run", str(tmp_path / "nope.pl"))
    assert missing.returncode == 2 and "no such file" in missing.stderr


def test_query_bindings_and_json(tmp_path):
    r = recall("query", "--no-kb", "member(X, [a, 'B']), Y = f(X)")
    assert r.stdout.splitlines() == ["X = a, Y = f(a).", "X = 'B', Y = f('B')."]
    j = recall("query", "--no-kb", "--json", "append(X, Y, [1])")
    assert json.loads(j.stdout) == [{"X": "[]", "Y": "[1]"}, {"X": "[1]", "Y": "[]"}]
    assert recall("query", "--no-kb", "--limit", "1", "between(1, inf, X)").stdout == "X = 1.\n"
    none = recall("query", "--no-kb", "fail")
    assert (none.returncode, none.stdout) == (1, "false.\n")
    assert recall("query", "--no-kb", "true").stdout == "true.\n"


def test_query_errors(tmp_path):
    bad = recall("query", "--no-kb", "foo(")
    assert bad.returncode == 2 and "syntax error" in bad.stderr and "Traceback" not in bad.stderr
    runaway = recall("query", "--no-kb", "--inferences", "10000", "repeat, fail")
    assert runaway.returncode == 2 and "inference limit" in runaway.stderr
    kb = tmp_path / "k.pl"
    kb.write_text("p(1). p(2).\n")
    assert recall("query", "--no-kb", "--kb", str(kb), "p(X)").stdout == "X = 1.\nX = 2.\n"


def test_help_on_every_command():
    for cmd in ("run", "query"):
        r = recall(cmd, "--help")
        assert r.returncode == 0 and "usage:" in r.stdout


def test_a_leading_bom_is_accepted(tmp_path):
    f = tmp_path / "bom.pl"
    f.write_bytes(b"\xef\xbb\xbfp(1).\n")
    r = recall("run", str(f), "-g", "p(X), write(X), nl")
    assert r.returncode == 0 and r.stdout == "1\n", r.stderr


def test_text_that_is_not_utf8_names_the_file_and_byte(tmp_path):
    f = tmp_path / "latin1.pl"
    f.write_bytes(b"p(a).\np(\xe9).\n")
    r = recall("run", str(f), "-g", "true")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert f"{f}: not UTF-8 text: byte 0xe9 at offset 8 (line 2)" in r.stderr


def test_query_and_the_top_level_print_an_answer_alike(tmp_path):
    """One answer printer (repl.answers) for recall query and the top level:
    fresh variables are named _A, _B as the top level names them, not by
    their memory address."""
    j = recall("query", "--no-kb", "--json", "length(L, 2), X = f(L, Y)")
    assert json.loads(j.stdout) == [{"L": "[_A, _B]", "X": "f([_A, _B], Y)"}]
    assert recall("query", "--no-kb", "length(L, 2)").stdout == "L = [_A, _B].\n"
