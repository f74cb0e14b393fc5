"""undo_to unbinds a trail's variables and runs its undo actions, newest
first, whether the trail is short (a pop per entry) or long (one slice)."""
import pytest

from recall.lang import Engine
from recall.lang.machine import UNDO_BY_SLICE
from recall.lang.terms import Atom, Var


@pytest.mark.parametrize("n", [0, 1, UNDO_BY_SLICE, UNDO_BY_SLICE + 1, 50])
@pytest.mark.parametrize("mark", [0, 3])
def test_undo_to_restores_what_is_above_the_mark_newest_first(n, mark):
    e = Engine()
    ran: list[int] = []
    kept = [Var() for _ in range(mark)]
    for v in kept:
        v.ref = Atom("kept")
        e.trail.append(v)
    bound = []
    for i in range(n):
        v = Var()
        v.ref = Atom("x")
        e.trail.append(v)
        bound.append(v)
        if i % 4 == 0:
            e.trail.append(lambda i=i: ran.append(i))
    e.undo_to(mark)
    assert len(e.trail) == mark
    assert all(v.ref is None for v in bound) and all(v.ref is not None for v in kept)
    assert ran == sorted((i for i in range(n) if i % 4 == 0), reverse=True)
