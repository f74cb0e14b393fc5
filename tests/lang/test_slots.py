"""A compiled clause's variables are numbered slots; the first SHARED_SLOTS
are one object each (never changed), past it each occurrence its own."""
from hypothesis import given
from hypothesis import strategies as st

from recall.lang.compile import SHARED_SLOTS, Local, compile_term, local_slot
from recall.lang.terms import Struct, Var


@given(st.lists(st.integers(0, 5), min_size=1, max_size=12))
def test_compiling_numbers_variables_in_order_with_shared_slots(picks):
    vs = [Var() for _ in range(6)]
    term = Struct("f", tuple(vs[i] for i in picks))
    slots: dict[int, int] = {}
    compiled = compile_term(term, slots)
    first = list(dict.fromkeys(picks))
    assert [a.i for a in compiled.args] == [first.index(i) for i in picks]
    assert all(a is local_slot(a.i) for a in compiled.args)


def test_a_slot_past_the_shared_ones_is_a_fresh_one_of_its_number():
    a, b = local_slot(SHARED_SLOTS + 3), local_slot(SHARED_SLOTS + 3)
    assert type(a) is Local and a.i == b.i == SHARED_SLOTS + 3 and a is not b
    assert local_slot(0) is local_slot(0) and local_slot(SHARED_SLOTS - 1).i == SHARED_SLOTS - 1
