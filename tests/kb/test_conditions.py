"""The condition language: one parse, the same meaning as holds/1."""
import pytest

from recall.kb.conditions import All, And, Implies, Lit, Not, Or, literals, negated, parse, positive_keys, to_goal
from recall.kb.state import State
from recall.lang import Engine, read_term, writeq


def term(text):
    return read_term(text)[0]


def test_parse_builds_one_tree():
    c = parse(term("[p(X), not(q(X)), all(Y, [a,b], r(Y)), (s ; t), ([u(Z)] -> [not(v(Z))])]"))
    assert type(c) is And and [type(x) for x in c.items] == [Lit, Not, All, Or, Implies]
    assert type(parse(term("\\+ p"))) is Not and type(parse(term("(p, q)"))) is And


def test_polarity_of_literals():
    c = parse(term("[p, not(q), all(X, [a], [r(X)] -> [not(s(X))]), (t ; not(w))]"))
    pol = {lit.key[0]: positive for lit, positive in literals(c)}
    assert pol == {"p": True, "q": False, "r": False, "s": False, "t": True, "w": False}
    assert positive_keys([c]) == {("p", 0), ("t", 0)}
    assert {lit.key[0] for lit in map(parse, negated(c))} == {"q", "s", "w"}


CONDITIONS = ["[f(a), not(f(b))]", "(f(a) ; f(b))", "all(X, [a, b], f(X))", "all(X, [a, b], [f(X)] -> [g(X)])",
              "[not(f(c)), (g(a) ; not(g(b)))]", "[f(X), g(X)]", "not([f(X), g(X)])"]


@pytest.mark.parametrize("facts", [[], ["f(a)"], ["f(a)", "f(b)"], ["f(a)", "g(a)"], ["f(b)", "g(b)", "f(a)"],
                                   ["g(a)", "g(b)"]])
@pytest.mark.parametrize("cond", CONDITIONS)
def test_to_goal_means_what_holds_means(cond, facts):
    e = Engine()
    e.declare_fluent("f", 1)
    e.declare_fluent("g", 1)
    state = State([term(f) for f in facts])
    with e.overlay(state):
        via_tree = e.once(to_goal(parse(term(cond))))
        via_holds = e.once(term(f"holds({cond})"))
    assert via_tree == via_holds


def test_overlay_restores_the_state():
    e = Engine()
    e.declare_fluent("f", 1)
    outer = State([term("f(a)")])
    e.state = outer
    with e.overlay(State([])):
        assert not e.once(term("f(a)"))
    assert e.state is outer and e.once(term("f(a)"))


def test_prove_keeps_the_first_proofs_bindings():
    e = Engine()
    e.consult_text("p(1). p(2).")
    goal, _ = read_term("p(X)")
    mark = len(e.trail)
    assert e.prove(goal)
    assert writeq(goal) == "p(1)"
    e.undo_to(mark)
    assert writeq(goal) == "p(_)" or writeq(goal).startswith("p(_")
