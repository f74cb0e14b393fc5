"""settle_heap: what is alive is frozen out of the collector's walks, and a
cycle frozen once that dies later is still freed by the next settle."""
import gc
import weakref

from recall.lang.memory import settle_heap


class _Node:
    def __init__(self) -> None:
        self.other = self


def test_survivors_are_frozen_and_a_cycle_that_died_since_is_freed():
    try:
        node = _Node()
        gone = weakref.ref(node)
        settle_heap()
        assert gc.get_freeze_count() > 0
        assert gone() is not None
        del node
        gc.collect()                     # the collector alone no longer looks at it
        assert gone() is not None
        settle_heap()
        assert gone() is None
    finally:
        gc.unfreeze()
