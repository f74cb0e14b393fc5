"""Pred.extend (a fact file's runs) files clauses exactly as Pred.add one
by one does: the same clauses, first-argument buckets and variable clauses,
in the same order, whatever mix of keys and variables comes before."""
from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang.compile import Clause, local_slot
from recall.lang.database import Pred
from recall.lang.terms import Atom, Struct

FIRST = st.one_of(
    st.sampled_from([Atom("a"), Atom("b"), Atom("c")]),
    st.integers(0, 3),
    st.sampled_from([Struct("f", (Atom("x"),)), Struct("g", (Atom("x"), Atom("y")))]),
    st.just(None),                           # a variable there
)


def _clause(i: int, first) -> Clause:
    arg = local_slot(0) if first is None else first
    return Clause(Struct("p", (arg, i)), (), 1, "t", i)


def _filed(pred: Pred) -> tuple:
    return ([id(c) for c in pred.clauses], [id(c) for c in pred.var_clauses],
            {k: [id(c) for c in b] for k, b in pred.index.items()})


@settings(max_examples=200, deadline=None)
@given(before=st.lists(FIRST, max_size=6), run=st.lists(FIRST, max_size=20))
def test_extend_files_as_add_does(before, run):
    clauses = [_clause(i, f) for i, f in enumerate(before + run)]
    one_by_one, in_runs = Pred("p", 2), Pred("p", 2)
    for c in clauses:
        one_by_one.add(c)
    for c in clauses[:len(before)]:
        in_runs.add(c)
    in_runs.extend(clauses[len(before):])
    assert _filed(in_runs) == _filed(one_by_one)
