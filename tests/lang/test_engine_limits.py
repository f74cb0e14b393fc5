"""Stack safety, indexing, inference limit and interruption."""
import os
import signal
import threading

import pytest

from recall.lang import Engine, InferenceLimitExceeded, Interrupted


@pytest.fixture(scope="module")
def deep():
    e = Engine()
    e.consult_text("""
        len([], 0).
        len([_|T], N) :- len(T, M), N is M+1.
        loop :- loop.
        count(N, N) :- !.
        count(I, N) :- I1 is I+1, count(I1, N).
    """)
    return e


def test_million_element_length(deep):
    assert deep.once_text("length(L, 1000000), length(L, N), N == 1000000") is not None


def test_million_numlist_sum(deep):
    assert deep.once_text("numlist(1, 1000000, L), sum_list(L, S)")["S"] == 500000500000


def test_million_deep_non_tail_recursion(deep):
    sol = deep.once_text("numlist(1, 1000000, L), len(L, N)")
    assert sol["N"] == 1000000


def test_first_argument_index_does_not_scan():
    e = Engine()
    e.consult_text("\n".join(f"f(k{i}, {i})." for i in range(100_000)))
    pred = e.preds[("f", 2)]
    from recall.lang.terms import Atom
    assert len(pred.candidates(Atom("k77777"))) == 1
    e.inferences = 0
    assert e.once_text("f(k77777, X)")["X"] == 77777
    assert e.inferences == 1


def test_asserted_facts_are_indexed_too():
    e = Engine()
    e.consult_text("fill :- between(1, 100000, I), assertz(g(I, x)), fail. fill.")
    e.once_text("fill")
    assert len(e.preds[("g", 2)].candidates(4242)) == 1


def test_inference_limit_stops_runaway_and_engine_stays_usable(deep):
    deep.inference_limit = 50_000
    try:
        with pytest.raises(InferenceLimitExceeded) as info:
            deep.once_text("loop")
        assert "inference limit" in str(info.value)
        assert deep.once_text("atom_length(ok, N)") == {"N": 2}
        assert deep.once_text("count(0, 100)") is not None
    finally:
        deep.inference_limit = 0


def test_ctrl_c_stops_query_and_engine_stays_usable(deep):
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(Interrupted) as info:
            deep.once_text("loop")
        assert "interrupted" in str(info.value)
    finally:
        timer.cancel()
    assert len(deep.trail) == 0
    assert deep.once_text("count(0, 1000)") is not None
