"""Tabling (issue 23): `:- table` makes left-, right- and mutually recursive
programs terminate with every answer once, top down (linear tabling with
completion) and bottom up (semi-naive, for Datalog); the programs of
tests/lang/tabling print what swipl prints (their .out files were recorded
from swipl -- dynamic_edges.out from recall: tables follow assert and
retract, where SWI's need `incremental`)."""
import io
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from recall.lang import Engine, InferenceLimitExceeded, PrologError, datalog, tabling
from recall.lang.errors import RecallError
from recall.lang.terms import Atom

HERE = Path(__file__).parent / "tabling"
PROGRAMS = sorted(HERE.glob("*.pl"))
SWIPL = shutil.which("swipl")
SWI_DIFFERS = {"dynamic_edges"}          # docs/conformance.md: tables are invalidated by assert/retract


def run_main(program: Path) -> str:
    e = Engine()
    e.out = io.StringIO()
    e.consult_file(str(program))
    assert e.once_text("main") is not None
    return e.out.getvalue()


@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.stem)
def test_a_tabled_program_prints_what_swipl_prints(program):
    assert run_main(program) == program.with_suffix(".out").read_text()


@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.stem)
def test_top_down_tables_give_the_answers_bottom_up_gives(program, monkeypatch):
    monkeypatch.setattr(datalog, "program", lambda *a: None)
    assert run_main(program) == program.with_suffix(".out").read_text()


@pytest.mark.skipif(SWIPL is None, reason="swipl not installed (apt-get install swi-prolog-nox)")
@pytest.mark.parametrize("program", [p for p in PROGRAMS if p.stem not in SWI_DIFFERS], ids=lambda p: p.stem)
def test_recall_run_prints_what_swipl_prints(program):
    mine = subprocess.run([sys.executable, "-m", "recall", "run", str(program), "-g", "main"], capture_output=True,
                          text=True, timeout=300)
    swi = subprocess.run([SWIPL, "-g", "main", "-t", "halt", str(program)], capture_output=True, text=True,
                         timeout=300)
    assert mine.stdout == swi.stdout and mine.returncode == swi.returncode == 0


def test_eight_programs_or_more():
    assert len(PROGRAMS) >= 8


def engine(text: str) -> Engine:
    e = Engine()
    e.out = io.StringIO()
    e.warnings_seen = []
    e.warn = e.warnings_seen.append
    e.consult_text(text, "t.pl")
    return e


LEFT = """:- table path/2.
edge(a, b). edge(b, c). edge(c, a).
path(X, Y) :- path(X, Z), edge(Z, Y).
path(X, Y) :- edge(X, Y).
"""


def test_a_left_recursive_program_that_loops_untabled_terminates():
    untabled = engine(LEFT.replace(":- table path/2.\n", ""))
    untabled.inference_limit = 100_000
    with pytest.raises((InferenceLimitExceeded, PrologError)):
        untabled.once_text("path(a, d)")
    e = engine(LEFT)
    assert e.once_text("path(a, d)") is None
    assert sorted(str(s["Y"]) for s in e.solve_text("path(a, Y)")) == ["Atom('a')", "Atom('b')", "Atom('c')"]


def test_a_datalog_program_is_evaluated_bottom_up_and_another_top_down():
    e = engine(LEFT + ":- table fib/2.\nfib(0, 0).\nfib(1, 1).\n"
               "fib(N, F) :- N > 1, A is N - 1, B is N - 2, fib(A, FA), fib(B, FB), F is FA + FB.\n")
    assert e.once_text("path(a, a)") is not None and e.once_text("fib(20, 6765)") is not None
    reg = tabling.tables(e)
    assert reg.bottom_up[("path", 2)] is not None
    assert reg.bottom_up[("fib", 2)] is None


GUARDED = """:- table r/2.
:- dynamic bad/1.
e(a, b). e(b, c). e(c, d).
bad(c).
r(X, Y) :- e(X, Y), \\+ bad(Y).
r(X, Y) :- r(X, Z), e(Z, Y), \\+ bad(Y).
"""


def _pairs(e, goal="r(X, Y)"):
    return sorted((s["X"].name, s["Y"].name) for s in e.solve_text(goal))


def test_a_negated_table_of_facts_is_evaluated_bottom_up_as_a_filter():
    e = engine(GUARDED)
    assert _pairs(e) == [("a", "b"), ("c", "d")]
    assert tabling.tables(e).bottom_up[("r", 2)] is not None
    assert tabling.relation(e, ("r", 2)) == {(Atom("a"), Atom("b")), (Atom("c"), Atom("d"))}


@pytest.mark.parametrize("change, why", [
    ("r(X, Y) :- e(X, Y), \\+ bad(Y).", "r(X, Y) :- e(X, Y), \\+ bad(_).\n"),     # a variable no goal binds
    (":- dynamic bad/1.\n", ":- table bad/1.\nbad(z) :- e(z, z).\n"),             # the negated table has rules
])
def test_an_unsafe_or_rule_defined_negation_is_left_to_the_top_down_tables(change, why):
    e = engine(GUARDED.replace(change, why))
    list(e.solve_text("r(X, Y)"))
    assert tabling.tables(e).bottom_up[("r", 2)] is None
    assert tabling.relation(e, ("r", 2)) is None


def test_as_top_down_keeps_a_datalog_program_top_down():
    e = engine(LEFT.replace(":- table path/2.", ":- table path/2 as top_down."))
    assert len(list(e.solve_text("path(X, Y)"))) == 9
    assert tabling.tables(e).bottom_up[("path", 2)] is None


def test_tables_follow_assert_and_retract():
    e = engine(LEFT.replace("edge(a, b). edge(b, c). edge(c, a).", ":- dynamic(edge/2).\nedge(a, b)."))
    assert [str(s["Y"]) for s in e.solve_text("path(a, Y)")] == ["Atom('b')"]
    assert e.once_text("assertz(edge(b, c))") is not None
    assert len(list(e.solve_text("path(a, Y)"))) == 2
    assert e.once_text("retract(edge(a, b))") is not None
    assert list(e.solve_text("path(a, Y)")) == []


def test_a_non_stratified_program_is_an_error_not_a_hang():
    e = engine(":- table p/0, q/0.\np :- \\+ q.\nq :- \\+ p.\n")
    with pytest.raises(PrologError) as err:
        e.once_text("p")
    assert "non_stratified_program" in str(err.value) and "p/0" in str(err.value)
    caught = engine(":- table p/0, q/0.\np :- \\+ q.\nq :- \\+ p.\n"
                    "main :- catch(p, error(permission_error(_, non_stratified_program, _), _), write(caught)).\n")
    assert caught.once_text("main") is not None and caught.out.getvalue() == "caught"


def test_a_negative_cycle_below_another_table_is_found_too():
    e = engine(":- table r/0, p/0, q/0.\nr :- p.\np :- \\+ q.\nq :- \\+ p.\n")
    with pytest.raises(PrologError) as err:
        e.once_text("r")
    assert "non_stratified_program" in str(err.value) and "q/0" in str(err.value)
    assert not tabling.tables(e).stack


def test_a_table_without_end_stops_at_the_inference_limit_and_keeps_nothing_half_made():
    e = engine(":- table p/1.\np(z).\np(s(X)) :- p(X).\n:- table q/1.\nq(1). q(2).\n")
    assert len(list(e.solve_text("q(X)"))) == 2
    e.inference_limit = 200_000
    with pytest.raises(InferenceLimitExceeded):
        e.once_text("p(X), X == foo")
    reg = tabling.tables(e)
    assert not reg.stack and all(t.complete for t in reg.by_call.values())
    assert e.once_text("p(s(s(z)))") is not None                      # a bound call: a finite table of its own
    assert len(list(e.solve_text("q(X)"))) == 2


@pytest.mark.parametrize("directive, error", [
    (":- table atom_length/2.", "No permission to modify static_procedure `atom_length/2'"),
    (":- table 3.", "Type error: `predicate_indicator' expected, found `3'"),
    (":- table foo/bar.", "Type error: `integer' expected, found `bar'"),
    (":- table p/1 as nonsense.", "Domain error: `tabled_mode' expected, found `nonsense'"),
    (":- table X.", "Arguments are not sufficiently instantiated"),
])
def test_a_bad_table_directive_is_an_iso_error_with_its_file_and_line(directive, error):
    e = engine("a.\n" + directive + "\n")
    [warning] = e.warnings_seen
    assert "t.pl:2" in warning and error in warning


def test_a_tabled_predicate_without_clauses_is_unknown_as_in_swi():
    e = engine(":- table q/1.\n")
    with pytest.raises(PrologError) as err:
        e.once_text("q(1)")
    assert "Unknown procedure: q/1" in str(err.value)
    assert not tabling.tables(e).by_call


def test_predicate_property_and_clause_see_a_tabled_predicate():
    e = engine(LEFT)
    assert e.once_text("predicate_property(path(_, _), tabled)") is not None
    assert e.once_text("predicate_property(path(_, _), number_of_clauses(2))") is not None
    assert e.once_text("predicate_property(P, defined), functor(P, N, _), sub_atom(N, 0, _, _, '$tabled')") is None
    assert e.once_text("clause(path(X, Y), edge(X, Y))") is not None


def test_abolish_all_tables_recomputes():
    e = engine(LEFT)
    assert len(list(e.solve_text("path(X, Y)"))) == 9
    assert e.once_text("abolish_all_tables") is not None
    assert not tabling.tables(e).by_call and not tabling.tables(e).bottom_up
    assert len(list(e.solve_text("path(X, Y)"))) == 9


def test_the_bench_compares_answers_with_its_peers():
    out = subprocess.run([sys.executable, str(Path(__file__).parents[2] / "bench" / "datalog.py"), "--chain", "20",
                          "--nodes", "30", "--edges", "40", "--repeat", "1"], capture_output=True, text=True,
                         timeout=600)
    assert out.returncode == 0, out.stderr
    rows = [line for line in out.stdout.splitlines() if line.startswith(("chain", "random"))]
    assert len(rows) == 4 and all(line.endswith("yes") for line in rows)


def test_recall_errors_are_recall_errors():
    assert issubclass(InferenceLimitExceeded, RecallError)
