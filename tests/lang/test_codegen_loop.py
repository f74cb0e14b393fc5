"""Deterministic self-recursion run as a loop (lang.codegen_loop): the same
answers, bindings, failures and inference counts as the machine's own
dispatch, the inference limit where it was, and the loop dropped when the
predicate's clauses change."""
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang import Engine, codegen_loop
from recall.lang.database import UNBUILT
from recall.lang.errors import InferenceLimitExceeded

PROGRAM = """
app([], L, L).
app([H|T], L, [H|R]) :- app(T, L, R).
rev([], A, A).
rev([H|T], A, R) :- rev(T, [H|A], R).
nrev([], []).
nrev([H|T], R) :- nrev(T, RT), app(RT, [H], R).
walk(stop, stop).
walk(f(X), Y) :- walk(X, Y).
walk(g(X, _), Y) :- walk(X, Y).
pick([X|_], X).
pick([_|T], X) :- pick(T, X).
"""


def engine(loops: bool) -> Engine:
    e = Engine()
    e.consult_text(PROGRAM)
    if not loops:
        for p in e.preds.values():
            p.loop = None
    return e


def run(e: Engine, goal: str) -> tuple[str, int]:
    """Every answer (the goal as solved, its variables numbered) and the inferences."""
    before = e.inferences
    found = e.once_text(f"findall(({goal}), ({goal}), L), copy_term(L, C), numbervars(C, 0, _), "
                        f"format(atom(A), '~q', [C])")
    return found["A"].name, e.inferences - before


GOALS = st.sampled_from([
    "app({a}, {b}, L)", "app({a}, L, {c})", "app(X, Y, {c})", "app({a}, {b}, {c})", "rev({a}, [], R)",
    "rev({a}, {b}, {c})", "nrev({a}, R)", "app({a}, [x|T], [Z|{b}])", "(app({a}, {b}, L), fail ; true)",
    "pick({a}, X)"])
LISTS = st.lists(st.sampled_from(["1", "2", "a", "_", "f(_)"]), max_size=12).map(lambda xs: f"[{', '.join(xs)}]")


@settings(max_examples=150, deadline=None)
@given(GOALS, LISTS, LISTS, LISTS)
def test_the_loop_answers_as_the_machine_does(goal, a, b, c):
    text = goal.format(a=a, b=b, c=c)
    assert run(engine(True), text) == run(engine(False), text)


def test_which_predicates_qualify():
    e = engine(True)
    e.once_text("app([1], [2], _), rev([1], [], _), nrev([1], _), walk(f(stop), _), pick([1], _)")
    loops = {key for key, p in e.preds.items() if p.loop not in (None, UNBUILT)}
    assert loops == {("app", 3), ("rev", 3), ("walk", 2)}      # nrev: two goals; pick: a variable first


def test_a_compound_first_argument_picks_its_clause():
    e = engine(True)
    assert e.once_text("walk(f(g(f(stop), x)), Y)") == {"Y": e.once_text("Y = stop")["Y"]}
    assert e.once_text("walk(h(stop), _)") is None


@pytest.mark.parametrize("limit", [1, 2, 7, 40, 41, 100])
def test_the_inference_limit_falls_where_it_did(limit):
    counts = []
    for loops in (True, False):
        e = engine(loops)
        e.inference_limit = limit
        try:
            e.once_text("numlist(1, 60, L), app(L, [x], _)")
            counts.append(("done", e.inferences))
        except InferenceLimitExceeded:
            counts.append(("limit", e.inferences))
    assert counts[0] == counts[1]


def test_a_million_deep_append_runs():
    e = engine(True)
    assert e.once_text("numlist(1, 1000000, L), app(L, [end], R), last(R, X), length(R, N)")["N"] == 1000001


def test_changing_the_clauses_drops_the_loop():
    e = Engine()
    e.consult_text("len([], zero).\nlen([_|T], N) :- len(T, N).\n")
    assert repr(e.once_text("len([a, b], N)")["N"]) == repr(e.once_text("N = zero")["N"])
    assert e.preds[("len", 2)].loop not in (None, UNBUILT)
    e.consult_text("len([], none).\nlen([_|T], N) :- len(T, N).\n", source="user2")
    assert e.preds[("len", 2)].loop is UNBUILT
    assert repr(e.once_text("len([a, b], N)")["N"]) == repr(e.once_text("N = none")["N"])


def test_a_dynamic_predicate_is_never_a_loop():
    e = Engine()
    e.consult_text(":- dynamic(d/2).\nd([], end).\nd([_|T], X) :- d(T, X).\n")
    assert e.once_text("d([a], X)") is not None
    assert e.preds[("d", 2)].loop is None
    e.once_text("assertz(d(other, x))")
    assert e.once_text("d(other, X)") is not None


def test_the_machine_calls_the_loop_through_the_module(monkeypatch):
    """What the equal-answers test compares against is the machine without
    loops: with loop_function made to refuse, nothing qualifies."""
    monkeypatch.setattr(codegen_loop, "loop_function", lambda pred, engine: None)
    e = Engine()
    e.consult_text(PROGRAM)
    e.once_text("app([1], [2], _)")
    assert e.preds[("app", 3)].loop is None


def test_a_tabled_predicate_keeps_its_tables():
    """Its recursive call goes through the tables, which find it a variant
    of the call being evaluated: no answer, in a few inferences (a loop
    would go round until the machine's next poll)."""
    e = Engine()
    e.consult_text(":- table q/2.\nq([], x).\nq([H|T], X) :- q([H|T], X).\n")
    before = e.inferences
    assert e.once_text("q([a], X)") is None
    assert e.inferences - before < 100
    assert repr(e.once_text("q([], X)")["X"]) == repr(e.once_text("X = x")["X"])


def test_binding_the_entry_to_something_else_drops_the_loop():
    from recall.lang.dispatch import K_DET
    e = engine(True)
    e.once_text("app([1], [2], _)")
    p = e.preds[("app", 3)]
    assert p.loop not in (None, UNBUILT)
    e.set_entry(("app", 3), K_DET, lambda engine, args: True)
    assert p.loop is UNBUILT
    from recall.lang import codegen_loop as cl
    assert cl.loop_function(p, e) is None          # its calls no longer reach it
