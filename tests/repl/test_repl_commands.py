"""Answer text, listing/portray_clause, help, show_frame, command providers."""
from __future__ import annotations

import io
import shutil
import subprocess
from pathlib import Path

import pytest

from recall.lang import Engine
from recall.lang.reader import read_items
from recall.repl import commands
from recall.repl.answers import format_answer, portray_clause
from tests.repl.repl_support import drive, make_top, script

FIG2 = str(Path(__file__).resolve().parents[1] / "data" / "fig2_assemble_component.kb")


def first_answer(query: str) -> str:
    e = Engine()
    item = read_items(query, ops=e.ops)[0]
    for _ in e.run(item.term):
        return format_answer(item.varnames, e.ops)
    return "false"


# What SWI-Prolog 9 prints for these (checked against swipl; see the comparison test below).
ANSWERS = [
    ("X = Y.", "X = Y"),
    ("X = Y, Y = 1.", "X = Y, Y = 1"),
    ("Y = X, Z = f(X).", "Y = X,\nZ = f(X)"),
    ("X = Y, Y = Z, W = g(X).", "X = Y, Y = Z,\nW = g(Z)"),
    ("X = f(_Y).", "X = f(_Y)"),
    ("X = _Y, Z = f(_Y).", "X = _Y,\nZ = f(_Y)"),
    ("X = f(_).", "X = f(_)"),
    ("X = f(A, B, A), B = 1.", "X = f(A, 1, A),\nB = 1"),
    ("copy_term(X-Y, Z).", "Z = _-_"),
    ("copy_term(f(A, B, A), C).", "C = f(_A, _, _A)"),
    ("X = 1, Y = 1, Z = 2.", "X = Y, Y = 1,\nZ = 2"),
    ("X = [_, _], Y = X.", "X = Y, Y = [_, _]"),
    ("X = \"str\", Y = 'hello world', Z = [1, 2|T].", "X = \"str\",\nY = 'hello world',\nZ = [1, 2|T]"),
    ("X = (a, b).", "X = (a, b)"),
    ("X = (a :- b).", "X = (a:-b)"),
    ("X = {a, b}.", "X = {a, b}"),
    ("X = 1 + 2 * 3.", "X = 1+2*3"),
    ("true.", "true"),
]


@pytest.mark.parametrize("query, text", ANSWERS)
def test_answer_text(query, text):
    assert first_answer(query) == text


@pytest.mark.parametrize("query, text", [
    ("X = f(X).", "X = f(X)"),
    ("X = [a, b|X].", "X = [a, b|X]"),
    ("X = f(Y), Y = g(X).", "X = f(g(X)),\nY = g(f(Y))"),
])
def test_cyclic_answers_terminate(query, text):
    # No occurs check: these bindings are cyclic terms; the answer must still print.
    assert first_answer(query) == text


@pytest.mark.skipif(shutil.which("swipl") is None, reason="swipl not installed")
def test_answer_text_matches_swipl():
    queries = "\n".join(q for q, _ in ANSWERS) + "\n"
    swi = subprocess.run(["swipl", "--quiet", "--no-packs"], input=queries, capture_output=True,
                         text=True, timeout=60)
    ours = script(queries)
    assert ours.out + "\n" == swi.stdout      # swipl ends the (unshown) last prompt line at EOF


CLAUSES = """\
foo(a).
foo(X) :- bar(X, _), baz.
foo(X) :- ( X > 1 -> write(big) ; X < 0 -> write(neg) ; write(small) ), nl.
foo([H|T]) :- \\+ member(H, T), findall(Y, (member(Y, T), Y > H), _L), !.
foo(X) :- ( X = 1 ; X = 2 ), format("~w~n", [X]).
bar(_, _).
baz.
"""

LISTING = """\
foo(a).
foo(A) :-
    bar(A, _),
    baz.
foo(A) :-
    (   A>1
    ->  write(big)
    ;   A<0
    ->  write(neg)
    ;   write(small)
    ),
    nl.
foo([A|B]) :-
    \\+ member(A, B),
    findall(C,
            ( member(C, B),
              C>A
            ),
            _),
    !.
foo(A) :-
    (   A=1
    ;   A=2
    ),
    format("~w~n", [A]).

"""


def test_listing_prints_clauses_like_swi():
    e = Engine()
    e.consult_text(CLAUSES)
    s = script("listing(foo).\nlisting(bar/2).\n", engine=e)
    assert s.out == LISTING + "true.\n\n" + "bar(_, _).\n\ntrue.\n\n"


def test_listing_of_a_dynamic_predicate():
    s = script("assertz(dyn(1)), assertz((dyn(X) :- dyn(Y), X is Y+1)).\nlisting(dyn).\n")
    assert s.out.endswith(":- dynamic dyn/1.\n\ndyn(1).\ndyn(A) :-\n    dyn(B),\n    A is B+1.\n\ntrue.\n\n")


def test_listing_of_an_unknown_name_is_an_error_and_of_a_builtin_says_foreign():
    s = script("listing(no_such_thing).\nlisting(atom_length/2).\n")
    assert "ERROR: " in s.err and "Unknown procedure: no_such_thing" in s.err
    assert s.out == "%   Foreign: atom_length/2\n\ntrue.\n\n"


def test_listing_zero_lists_the_users_predicates_not_the_library():
    e = Engine()
    e.consult_text("mine(1).\n")
    s = script("listing.\n", engine=e)
    assert s.out == "mine(1).\n\ntrue.\n\n"


@pytest.mark.parametrize("clause, text", [
    ("f(X, Y, X, _)", "f(A, _, A, _).\n"),
    ("(a :- b, c)", "a :-\n    b,\n    c.\n"),
    ("[1, 2]", "[1, 2].\n"),
    ("(a :- \\+ e, catch(x, E, (print(E), nl)))",
     "a :-\n    \\+ e,\n    catch(x,\n          A,\n          ( print(A),\n            nl\n          )).\n"),
    ("(:- dynamic foo/1)", ":- dynamic foo/1.\n"),
])
def test_portray_clause(clause, text):
    e = Engine()
    term = read_items(clause + ".", ops=e.ops)[0].term
    assert portray_clause(term, e.ops) == text
    assert script(f"portray_clause({clause}).\n").out == text + "true.\n\n"


@pytest.mark.skipif(shutil.which("swipl") is None, reason="swipl not installed")
def test_portray_clause_matches_swipl(tmp_path):
    path = tmp_path / "c.pl"
    path.write_text(CLAUSES)
    queries = "".join(f"portray_clause(({line.rstrip('.')})).\n" for line in CLAUSES.splitlines())
    swi = subprocess.run(["swipl", "--quiet", "--no-packs"], input=queries, capture_output=True,
                         text=True, timeout=60)
    assert script(queries).out + "\n" == swi.stdout


def test_help_lists_the_commands():
    s = script("help.\n")
    for word in ("consult", "listing", "show_frame", "halt", "Ctrl-C", "Ctrl-D"):
        assert word in s.out


# -- show_frame ----------------------------------------------------------------


def test_show_frame_piped_is_exactly_what_lang_writes():
    plain = Engine()
    plain.consult_file(FIG2)
    buf = io.StringIO()
    plain.out = buf
    assert plain.once(read_items("show_frame(assemble_component).")[0].term)
    expected = buf.getvalue()
    assert expected.startswith("Frame: assemble_component {\n")

    e = Engine()
    e.consult_file(FIG2)
    s = script("show_frame(assemble_component).\n", engine=e)
    assert s.out == expected + "true.\n\n"


def test_show_frame_on_a_terminal_is_rendered_with_rich():
    e = Engine()
    e.consult_file(FIG2)
    top, out, err = make_top(e, None, rich_output=True)
    top.interactive = False
    top.run_script(io.StringIO("show_frame(assemble_component).\n"))
    text = out.getvalue()
    assert "assemble_component" in text
    assert "╭" in text and "╰" in text              # a rich panel
    assert "op_cost" in text and "get_op_expansion" in text
    assert text.rstrip().endswith("true.")


def test_show_frame_captured_by_with_output_to_stays_plain_text():
    e = Engine()
    e.consult_file(FIG2)
    top, out, err = make_top(e, None, rich_output=True)
    top.interactive = False
    top.run_script(io.StringIO("with_output_to(string(S), show_frame(assemble_component)), "
                               "sub_string(S, 0, 27, _, Head).\n"))
    assert 'Head = "Frame: assemble_component {"' in out.getvalue(), err.getvalue()
    assert "╭" not in out.getvalue()


# -- command providers ---------------------------------------------------------


def test_command_providers_are_called_at_start_up(monkeypatch):
    seen = []

    def provider(engine, toplevel):
        seen.append(toplevel)
        toplevel.add_help("plan(Problem).           the nominal plan")

        @engine.det("plan", 1)
        def _plan(e, a):
            e.out.write("planned\n")
            return True

    monkeypatch.setattr(commands, "COMMAND_PROVIDERS", list(commands.COMMAND_PROVIDERS))
    commands.register_provider(provider)
    commands.register_provider("no_such_module_yet:install")     # a later issue's: skipped
    s = drive("plan(cranfield).\rhelp.\r")
    assert len(seen) == 1
    assert s.out.startswith("planned\ntrue.\n\n")
    assert "plan(Problem)" in s.out
    assert s.err == ""


def test_a_broken_provider_is_a_warning_not_a_crash(monkeypatch):
    def provider(engine, toplevel):
        raise RuntimeError("oops")

    monkeypatch.setattr(commands, "COMMAND_PROVIDERS", list(commands.COMMAND_PROVIDERS) + [provider])
    s = drive("true.\r")
    assert "oops" in s.err
    assert s.out == "true.\n\n"
