"""Streams: the standard streams follow engine.out, sys.stdin and
sys.stderr; read/1 from standard input reads term by term; files."""
from __future__ import annotations

import io
import subprocess
import sys

import pytest

from recall.lang import Engine, PrologError, PrologSyntaxError
from recall.lang.builtins.registry import DuplicateBuiltin, Registry, merge


@pytest.fixture
def e() -> Engine:
    engine = Engine()
    engine.out = io.StringIO()
    return engine


def _reads(e: Engine, text: str, n: int) -> list[str]:
    e.input = io.StringIO(text)
    sol = e.once_text(f"findall(T, (between(1, {n}, _), read(T)), Ts), format(atom(A), '~q', [Ts])")
    return sol["A"].name


def test_two_terms_on_one_line_of_standard_input(e):
    assert _reads(e, "a. b.\nc.\n", 4) == "[a,b,c,end_of_file]"


def test_a_full_stop_inside_a_block_comment_does_not_end_the_clause(e):
    assert _reads(e, "/* x. y.\n z. */ f(1).\n", 2) == "[f(1),end_of_file]"


def test_a_comment_after_the_last_clause_is_the_end_of_file(e):
    assert _reads(e, "last.\n% a comment\n/* and a block */\n", 2) == "[last,end_of_file]"


def test_quoted_text_and_char_codes_with_full_stops(e):
    assert _reads(e, "'a. b'. \"c. d\". 0'. . 1.5.\n", 4) == "['a. b',\"c. d\",46,1.5]"


def test_a_term_spread_over_lines(e):
    assert _reads(e, "f(a,\n  b\n).\n", 1) == "[f(a,b)]"


def test_a_syntax_error_skips_to_the_end_of_its_clause(e):
    e.input = io.StringIO("foo bar. baz.\n")
    sol = e.once_text("catch(read(_), error(syntax_error(M), _), true), read(T)")
    assert sol["T"].name == "baz"


def test_a_quote_open_at_a_line_end_ends_its_clause_there(e):
    """read/1 cuts the clause at the line end (lang/clause_text.py), as the
    top level does: the next read starts on the next line."""
    e.input = io.StringIO("t('abc\ndef').\nu(1).\nv('a\\\nb').\n")
    sol = e.once_text("catch(read(_), error(syntax_error(M1), C1), true), "
                      "catch(read(_), error(syntax_error(M2), _), true), read(U), read(V)")
    assert sol["M1"].name == sol["M2"].name == "unterminated quoted text"
    assert sol["C1"].args[1].value.startswith("user_input:1:")
    assert (str(sol["U"]), sol["V"].args[0].name) == ("Struct('u', (1,))", "ab")


def test_consult_reports_a_quote_open_at_a_line_end_on_its_line(tmp_path):
    path = tmp_path / "q.pl"
    path.write_text("t('abc\ndef').\nu(1).\n")
    with pytest.raises(PrologSyntaxError, match=r"q\.pl:1:3: syntax error: unterminated quoted text"):
        Engine().consult_file(str(path))


def test_an_unfinished_clause_at_the_end_is_a_syntax_error(e):
    e.input = io.StringIO("foo(")
    sol = e.once_text("catch(read(_), error(E, _), true)")
    assert sol["E"].name == "syntax_error"


def test_read_term_options_on_standard_input(e):
    e.input = io.StringIO("p(X, _Y, Z, X, _).\n")
    sol = e.once_text("read_term(T, [variable_names(V), singletons(S), variables(Vs)]), "
                      "length(Vs, NV), format(atom(A), '~w ~w', [V, S])")
    assert sol["NV"] == 4
    names = sol["A"].name
    assert names.startswith("[X=") and "_Y=" in names and "Z=" in names


def test_write_to_user_error_goes_to_standard_error(e, capsys):
    e.once_text("write(user_error, oops), nl(user_error), write(user_output, fine)")
    assert capsys.readouterr().err == "oops\n"
    assert e.out.getvalue() == "fine"


def test_current_output_follows_engine_out(e):
    e.once_text("write(one)")
    e.out = io.StringIO()
    e.once_text("current_output(S), write(S, two), format(S, '~w', [three])")
    assert e.out.getvalue() == "twothree"


def test_set_output_redirects_write_and_format(e, tmp_path):
    path = tmp_path / "out.txt"
    e.once_text(f"open('{path}', write, S), set_output(S), write(a), format('~w~n', [b]), nl, "
                "set_output(user_output), close(S), write(back)")
    assert path.read_text() == "ab\n\n"
    assert e.out.getvalue() == "back"


def test_closing_the_current_output_goes_back_to_user_output(e, tmp_path):
    path = tmp_path / "o.txt"
    e.once_text(f"open('{path}', write, S), set_output(S), close(S), write(visible)")
    assert e.out.getvalue() == "visible"


def test_files_read_back_what_was_written(e, tmp_path):
    path = tmp_path / "t.pl"
    e.once_text(f"open('{path}', write, S), writeq(S, f('A b', \"s\", [1])), write(S, '.'), nl(S), close(S)")
    sol = e.once_text(f"open('{path}', read, S), read(S, T), read(S, E), close(S)")
    assert str(sol["E"].name) == "end_of_file"
    assert sol["T"].name == "f"


def test_line_and_character_counts(e, tmp_path):
    path = tmp_path / "c.txt"
    path.write_text("ab\ncd")
    sol = e.once_text(f"open('{path}', read, S), get_char(S, _), get_char(S, _), get_char(S, _), "
                      "line_count(S, L), line_position(S, P), character_count(S, C), close(S)")
    assert (sol["L"], sol["P"], sol["C"]) == (2, 0, 3)


def test_an_error_names_the_predicate(e):
    with pytest.raises(PrologError) as info:
        e.once_text("open(nofile_here_xyz, read, _)")
    assert "open/3" in str(info.value)


def test_with_output_to_captures_current_output_and_restores_it(e):
    sol = e.once_text("with_output_to(string(S), (write(a), current_output(O), write(O, b))), write(after)")
    assert sol["S"].value == "ab"
    assert e.out.getvalue() == "after"


def test_recall_run_reads_standard_input_term_by_term(tmp_path):
    prog = tmp_path / "echo.pl"
    prog.write_text("main :- read(X), read(Y), read(Z), writeq([X, Y, Z]), nl.\n")
    proc = subprocess.run([sys.executable, "-m", "recall.repl.cli", "run", str(prog), "-g", "main"],
                          input="a. b. % c.\n/* d. */\n", capture_output=True, text=True, timeout=120)
    assert proc.stdout == "[a,b,end_of_file]\n"


def test_unknown_warning_says_so_and_fails(e):
    warnings: list[str] = []
    e.warn = warnings.append
    assert e.once_text("set_prolog_flag(unknown, warning), (no_such_pred_q(1) -> X = yes ; X = no)")["X"].name == "no"
    assert warnings and "no_such_pred_q/1" in warnings[0]


def test_a_builtin_registered_twice_fails_at_import():
    r = Registry("test")
    r.det("x", 1)(lambda e, a: True)
    with pytest.raises(DuplicateBuiltin):
        r.det("x", 1)(lambda e, a: True)
    other = Registry("other")
    other.det("x", 1)(lambda e, a: True)
    with pytest.raises(DuplicateBuiltin):
        merge([r, other])
    with pytest.raises(DuplicateBuiltin):
        merge([other], reserved=[("x", 1)])
