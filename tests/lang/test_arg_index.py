"""Just-in-time indexes on other arguments than the first (Pred.by_argument):
the same answers in the same order as a scan, fewer candidates, and no
stale index after the clauses change."""
from hypothesis import given, settings
from hypothesis import strategies as st

import recall.lang.machine as machine_module
from recall.lang import Engine

from .conftest import Prolog

ARG = st.sampled_from(["a", "b", "c", "d", "1", "2", "f(a)", "f(b)", "_"])


def _unifies(fact: tuple, call: tuple) -> bool:
    return all(x == "_" or y == "_" or x == y for x, y in zip(fact, call))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(ARG, ARG, ARG), min_size=1, max_size=30), st.tuples(ARG, ARG, ARG))
def test_answers_and_their_order_are_those_of_a_scan(facts, call):
    """Facts p/3 with atoms, numbers, compounds and variables anywhere; a
    call with any arguments bound: the facts it unifies with, in order."""
    pl = Prolog()
    pl.consult("\n".join(f"p({a}, {b}, {c}, {i})." for i, (a, b, c) in enumerate(facts)))
    args = ", ".join(x if x != "_" else f"V{j}" for j, x in enumerate(call))
    got = [int(s["I"]) for s in pl.all(f"p({args}, I)")]
    assert got == [i for i, f in enumerate(facts) if _unifies(f, call)]


def test_a_call_bound_on_another_argument_sees_only_its_clauses():
    """mate(Prod, Comp, ...) facts all share their first argument: a call
    with the component bound is narrowed to that component's clause; where
    the argument is unbound, or does not narrow, every clause stays."""
    e = Engine()
    e.consult_text("\n".join(f"m(prod, c{i}, p{i % 3})." for i in range(40)), "t.pl")
    pred = e.preds[("m", 3)]

    def candidates(call: str) -> int:
        goal = next(iter(e.solve_text(f"G = {call}")))["G"]
        return len(pred.by_argument(goal.args, pred.clauses))

    assert candidates("m(_, c17, _)") == 1
    assert candidates("m(prod, _, p1)") == 13     # the first bound argument that indexes: the third
    assert candidates("m(_, _, _)") == 40
    assert [s["P"].name for s in e.solve_text("m(_, c17, P)")] == ["p2"]
    assert len(list(e.solve_text("m(_, _, p1)"))) == 13


def test_the_index_follows_assert_and_retract():
    pl = Prolog()
    pl.consult(":- dynamic q/2.\n" + "\n".join(f"q(k, v{i})." for i in range(12)))
    assert pl.all("q(_, v3)") == [{}]
    pl.all("assertz(q(k, v3)), asserta(q(k, v3)), assertz(q(_, v3))")
    assert len(pl.all("q(_, v3)")) == 4
    pl.all("once(retract(q(k, v3)))")
    assert len(pl.all("q(_, v3)")) == 3
    pl.all("retractall(q(k, v3))")          # the clause q(_, v3) unifies too
    assert pl.all("q(_, v3)") == [] and len(pl.all("q(_, v4)")) == 1
    # the logical update view: a running call does not see what it asserts
    assert len(pl.all("q(_, v5), assertz(q(k, v5))")) == 1
    assert len(pl.all("q(_, v5)")) == 2


def test_the_threshold_is_only_an_optimization(monkeypatch):
    """With the indexes off the answers are the same."""
    text = "\n".join(f"r({i % 2}, x{i % 5}, {i})." for i in range(30))
    answers = []
    for threshold in (machine_module.JIT_INDEX_MIN, 10**9):
        monkeypatch.setattr(machine_module, "JIT_INDEX_MIN", threshold)
        pl = Prolog()
        pl.consult(text)
        answers.append([s["I"] for s in pl.all("r(_, x3, I)")] + [s["I"] for s in pl.all("r(1, x2, I)")])
    assert answers[0] == answers[1] and answers[0]


def test_assertz_keeps_the_index_so_a_growing_table_is_not_rebuilt_per_call():
    """A memo table that grows by assertz between lookups on its second
    argument: each new clause is filed in the index it has, not rebuilt;
    the index stays exact as the table grows."""
    e = Engine()
    e.consult_text(":- dynamic memo/2.\n" + "\n".join(f"memo(t, k{i})." for i in range(10)), "t.pl")
    pred = e.preds[("memo", 2)]
    assert len(list(e.solve_text("memo(_, k3)"))) == 1
    index = pred.arg_indexes[1]
    for i in range(10, 400):
        e.once_text(f"assertz(memo(t, k{i})), memo(_, k{i // 2})")
    assert pred.arg_indexes[1] is index                  # the same index, kept up to date
    assert len(index[0]) == 400 and all(len(b) == 1 for b in index[0].values())
    assert len(list(e.solve_text("memo(_, k399)"))) == 1
