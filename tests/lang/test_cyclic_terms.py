"""Cyclic terms (rational trees) end everywhere, with SWI-Prolog's results.

programs/cyclic.pl runs each operation on cyclic terms; its output under
recall must be EXPECTED, which is what swipl prints (checked in the same test
when swipl is installed).
"""
import io
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from recall.lang import Engine, InferenceLimitExceeded
from recall.lang.terms import SAFE_STEPS, Atom, Struct, Var, compare_terms, is_acyclic, term_equal
from recall.lang.writer import writeq

PROGRAM = Path(__file__).parent / "programs" / "cyclic.pl"
SWIPL = shutil.which("swipl")

EXPECTED = """\
unify_same:  yes
unify_unfolded:  yes
unify_differ:  no
unify_nested:  yes
equal:  yes
not_equal:  yes
compare_a: < yes
compare_b: > yes
compare_c: < yes
compare_eq: = yes
standard_order:  yes
ground_yes:  yes
ground_no:  no
term_variables: 2 yes
copy_term:  yes
copy_term_vars:  yes
length: @(error(type_error(list,S_1)),[S_1=[a|S_1]]) no
is_list:  no
msort: @(error(type_error(list,S_1)),[S_1=[a|S_1]]) no
msort_of_cyclic: 2 yes
sort_of_cyclic: 1 yes
assertz: error(representation_error(cyclic_term)) no
assertz_body: error(representation_error(cyclic_term)) no
atom_length: type_error yes
write: @(S_1,[S_1=f(S_1)]) yes
print_two: @(S_1,[S_1=f(S_1,S_2),S_2=g(S_2)]) yes
writeq_list: @(S_1,[S_1=[a,'B'|S_1]]) yes
print_shared: @(h(S_1,S_1),[S_1=k(S_1)]) yes
print_operators: @(S_1-S_2,[S_1=a+S_1,S_2= -S_2]) yes
print_inner: @(S_1,[S_1=f(g(S_1))]) yes
max_depth_term: f(f(f(f(f(...))))) yes
max_depth_list: [a,b|...] yes
format: @(S_1,[S_1=f(S_1)]) @(S_1,[S_1=f(S_1)]) yes
occurs_check:  no
univ: f/1 yes
findall:  yes
throw:  yes
memberchk_found:  yes
memberchk_missing: @(error(type_error(list,S_1)),[S_1=[a,b|S_1]]) no
nb_setval:  yes
"""


def test_cyclic_operations_end_with_swi_results():
    out = subprocess.run([sys.executable, "-m", "recall.repl.cli", "run", str(PROGRAM), "-g", "main"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout == EXPECTED
    if SWIPL is not None:
        swi = subprocess.run([SWIPL, "-g", "main", "-t", "halt", str(PROGRAM)],
                             capture_output=True, text=True, timeout=300)
        assert swi.stdout == EXPECTED


def cyclic(name: str = "f") -> Struct:
    """X = f(X), built as unification builds it."""
    v = Var()
    t = Struct(name, (v,))
    v.ref = t
    return t


def test_prolog_loops_over_a_cyclic_list_stop_at_the_inference_limit():
    e = Engine()
    e.inference_limit = 100_000
    for goal in ("L = [a|L], last(L, _)", "L = [a|L], append(L, [b], _)", "L = [a|L], member(b, L)",
                 "L = [a|L], nth0(I, L, b)"):
        with pytest.raises(InferenceLimitExceeded):
            e.once_text(goal)
    assert e.once_text("X = 1") == {"X": 1}


def test_cycles_longer_than_the_plain_walk():
    # Two cyclic lists of SAFE_STEPS+ cells that differ only after one full turn.
    def ring(n: int, last: str) -> Struct:
        head = Var()
        cell: object = head
        first = None
        for i in range(n):
            nxt = Var()
            s = Struct(".", (Atom(last if i == n - 1 else "x"), nxt))
            if first is None:
                first = s
            cell.ref = s if type(cell) is Var else None
            cell = nxt
        cell.ref = first
        return first
    n = SAFE_STEPS + 10
    a, b, c = ring(n, "y"), ring(n, "y"), ring(n, "z")
    e = Engine()
    assert term_equal(a, b) and compare_terms(a, b) == 0 and e.unify(a, b)
    assert not term_equal(a, c) and compare_terms(a, c) < 0
    mark = len(e.trail)
    assert not e.unify(a, c)
    e.undo_to(mark)
    assert not is_acyclic(a)


def test_cycle_without_variables_and_hashing():
    t = Struct("f", (Atom("a"),))
    t.args = (t,)                      # what setarg/3 can make
    assert writeq(t) == "@(S_1,[S_1=f(S_1)])"
    assert isinstance(hash(t), int)            # no RecursionError: an iterative hash
    assert term_equal(t, cyclic())


def test_term_to_atom_and_top_level_answer():
    e = Engine()
    assert e.once_text("X = f(X), term_to_atom(X, A)")["A"] == Atom("@(S_1,[S_1=f(S_1)])")
    from recall.repl.answers import format_answer
    x = Var()
    e.unify(x, Struct("f", (x,)))
    assert format_answer({"X": x}) == "X = f(X)"


def test_cyclic_error_culprit_prints():
    e = Engine()
    e.out = io.StringIO()
    with pytest.raises(Exception) as info:
        e.once_text("X = f(X), atom_length(X, _)")
    assert "S_1" in str(info.value)


@pytest.mark.parametrize("spec", ["(a/0, X)", "[a/0|X]"])
def test_a_cyclic_declaration_is_an_error_not_a_loop(spec):
    # SWI-Prolog loops on the conjunction; recall says the term is no indicator.
    e = Engine()
    answer = e.once_text(f"X = {spec}, catch(dynamic(X), error(E, _), true)")
    assert answer is not None and answer["E"].name == "type_error"
    assert e.once_text("current_predicate(a/0)") is None
