"""The bit positions of a fact mask, and a family task's masks renumbered
for its specialization: both as the plain definitions say, whatever the
density (kb.planning.task.ones takes a bit at a time when there are few)."""
from hypothesis import given
from hypothesis import strategies as st

from recall.kb.planning.task import SPARSE, ones
from recall.kb.planning.task_cache import _Renumbering

positions = st.sets(st.integers(min_value=0, max_value=400), max_size=60)


def _mask(bits: set[int]) -> int:
    return sum(1 << i for i in bits)


@given(positions)
def test_ones_lists_the_set_bits_lowest_first(bits):
    assert ones(_mask(bits)) == sorted(bits)


def test_ones_takes_both_ways():
    sparse = _mask(set(range(0, 3 * SPARSE, 3)))          # SPARSE bits: one at a time
    dense = sparse | 1 << 399                             # one more: a byte at a time
    assert ones(sparse) == list(range(0, 3 * SPARSE, 3))
    assert ones(dense) == [*range(0, 3 * SPARSE, 3), 399]


@given(st.dictionaries(st.integers(min_value=0, max_value=300), st.integers(min_value=0, max_value=300),
                       max_size=80), st.lists(positions, max_size=6))
def test_a_renumbered_mask_keeps_the_moved_facts_only(move, masks):
    renumber = _Renumbering(move, 401)
    for bits in masks + masks:                            # the second time from what it remembered
        expected = _mask({move[i] for i in bits if i in move})
        assert renumber(_mask(bits)) == expected
