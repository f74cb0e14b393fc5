"""Unification laws, checked on random terms."""
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang import Engine
from recall.lang.builtins import compare_terms
from recall.lang.terms import Atom, Struct, Var, resolve, term_equal

from .support import variant

names = st.sampled_from(["a", "b", "f", "g"])


def terms_with(vars_: list[Var]):
    leaves = st.one_of(names.map(Atom), st.integers(-3, 3), st.sampled_from(vars_))
    return st.recursive(leaves, lambda c: st.tuples(names, st.lists(c, min_size=1, max_size=3))
                        .map(lambda t: Struct(t[0], tuple(t[1]))), max_leaves=8)


@st.composite
def pairs(draw):
    vs = [Var(f"V{i}") for i in range(3)]
    return draw(terms_with(vs)), draw(terms_with(vs))



def _acyclic(t, budget: int = 10_000) -> bool:
    """False for the cyclic terms unification without occurs check can build."""
    from recall.lang.terms import deref
    stack = [t]
    while stack:
        budget -= 1
        if budget < 0:
            return False
        x = deref(stack.pop())
        if type(x) is Struct:
            stack.extend(x.args)
    return True


@settings(max_examples=400, deadline=None)
@given(pairs())
def test_unifier_makes_terms_identical_and_undo_restores(pair):
    a, b = pair
    e = Engine(load_library=False)
    before_a, before_b = resolve(a), resolve(b)
    mark = len(e.trail)
    if e.unify(a, b) and _acyclic(a) and _acyclic(b):
        assert term_equal(a, b)
    e.undo_to(mark)
    assert variant(resolve(a), before_a) and variant(resolve(b), before_b)


@settings(max_examples=400, deadline=None)
@given(pairs())
def test_unification_is_symmetric(pair):
    a, b = pair
    e = Engine(load_library=False)
    mark = len(e.trail)
    ab = e.unify(a, b)
    e.undo_to(mark)
    ba = e.unify(b, a)
    e.undo_to(mark)
    assert ab == ba


@settings(max_examples=300, deadline=None)
@given(pairs())
def test_standard_order_is_a_total_order(pair):
    a, b = pair
    c_ab, c_ba = compare_terms(a, b), compare_terms(b, a)
    assert c_ab == -c_ba
    assert (c_ab == 0) == term_equal(a, b)


@settings(max_examples=400, deadline=None)
@given(pairs(), st.booleans())
def test_python_equality_of_compounds_is_structural_identity(pair, bind):
    """Struct.__eq__ (what sets and dicts of facts use) agrees with ==/2, with
    variables bound (to each other, or to the other term's parts) or not,
    and equal compounds hash alike once resolved."""
    from recall.lang.terms import deref
    a, b = pair
    e = Engine(load_library=False)
    if bind:
        e.unify(a, b)
    a, b = deref(a), deref(b)
    if type(a) is Struct and type(b) is Struct and _acyclic(a) and _acyclic(b):
        assert (a == b) == term_equal(a, b)
        ra, rb = resolve(a), resolve(b)
        if ra == rb:
            assert hash(ra) == hash(rb)
