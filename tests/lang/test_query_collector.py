"""The cyclic collector during a query (lang/memory): paused by the query's
first memory poll, on for the caller's code while it holds an answer, back
as it was when the query ends however it ends; while paused, the poll
collects when the process has grown, and before it reports the budget
exceeded."""
from __future__ import annotations

import gc

import pytest

from recall.lang import Engine, PrologError, memory

PROGRAM = """
spin(N) :- between(1, N, _), fail.
spin(_).
"""
LONG = f"spin({2 * memory.POLL_INFERENCES})"     # past the first poll


@pytest.fixture
def engine() -> Engine:
    e = Engine()
    e.consult_text(PROGRAM)
    e.seen: list[bool] = []

    @e.det("seen", 0)
    def _seen(eng, args):
        eng.seen.append(gc.isenabled())
        return True

    return e


@pytest.fixture(autouse=True)
def collector_restored():
    before = gc.isenabled(), gc.get_threshold()
    yield
    assert (gc.isenabled(), gc.get_threshold()) == before, "the collector was left changed"
    gc.enable()


def test_paused_from_the_first_poll(engine):
    assert engine.once_text(f"seen, {LONG}, seen") is not None
    assert engine.seen == [True, False]
    assert gc.isenabled()


def test_a_short_query_leaves_it_alone(engine):
    assert engine.once_text("seen, between(1, 100, _), seen") is not None
    assert engine.seen == [True, True]


def test_queries_run_with_a_large_young_generation(engine):
    """The thresholds while any query is open; back when the last ends."""
    before = gc.get_threshold()
    seen = []

    @engine.det("thresholds", 0)
    def _thresholds(eng, args):
        seen.append(gc.get_threshold())
        return True

    outer = engine.solve_text("between(1, 2, _), thresholds")
    next(outer)
    engine.once_text("thresholds")
    outer.close()
    assert seen == [memory.QUERY_THRESHOLDS] * 2
    assert gc.get_threshold() == before


def test_on_while_the_caller_holds_an_answer(engine):
    threshold = gc.get_threshold()
    answers = engine.solve_text(f"between(1, 3, _), {LONG}, seen")
    for _ in answers:
        assert gc.isenabled()
        # the young generation's threshold is past what the query made
        assert gc.get_threshold()[0] >= memory.QUERY_THRESHOLDS[0]
        assert gc.get_threshold()[1:] == memory.QUERY_THRESHOLDS[1:]
    assert engine.seen == [False, False, False]
    assert gc.get_threshold() == threshold


def test_restored_when_the_caller_stops_early(engine):
    answers = engine.solve_text(f"between(1, 3, _), {LONG}, seen")
    next(answers)
    answers.close()
    assert gc.isenabled()
    answers = engine.solve_text(f"{LONG}, seen, between(1, 3, _)")
    next(answers)
    answers.close()
    assert gc.isenabled()


def test_restored_after_an_error(engine):
    with pytest.raises(PrologError):
        engine.once_text(f"{LONG}, seen, X is foo + 1")
    assert engine.seen == [False]
    assert gc.isenabled()


def test_a_query_inside_the_callers_code(engine):
    for _ in engine.solve_text(f"between(1, 2, _), {LONG}"):
        assert gc.isenabled()
        engine.once_text(f"{LONG}, seen")
        assert gc.isenabled()
    assert engine.seen == [False, False]


def test_answers_held_by_two_callers_released_out_of_order(engine):
    """The thresholds come back when the last lender is done, whichever
    order the callers let go in (queries nest, and may run in threads)."""
    threshold = gc.get_threshold()
    first = engine.solve_text(f"between(1, 2, _), {LONG}")
    next(first)
    second = engine.solve_text(f"between(1, 2, _), {LONG}")
    next(second)
    first.close()
    assert gc.isenabled()
    second.close()
    assert gc.get_threshold() == threshold


def test_a_query_a_builtin_runs_leaves_it_paused(engine):
    """The builtin's code is the paused query's: the query it runs turns the
    collector back on neither when it answers nor when it ends."""
    inside: list[bool] = []

    @engine.det("inner", 0)
    def _inner(eng, args):
        for _ in eng.solve_text("between(1, 2, _)"):
            inside.append(gc.isenabled())
        inside.append(gc.isenabled())
        return True

    engine.once_text(f"{LONG}, inner, seen")
    assert inside == [False, False, False]
    assert engine.seen == [False]
    assert gc.isenabled()


def test_a_long_proof_turns_it_back_on(engine):
    """prove/1 (explanation-based generalization's) pauses it as a query does."""
    from recall.lang.reader import read_term
    goal, _ = read_term(LONG)
    mark = len(engine.trail)
    assert engine.prove(goal)
    engine.undo_to(mark)
    assert gc.isenabled()


def test_left_alone_when_paused_already(engine):
    gc.disable()
    try:
        engine.once_text(f"{LONG}, seen")
        assert not gc.isenabled()
    finally:
        gc.enable()


def _scripted_rss(monkeypatch, values):
    it = iter(values)
    last = [0]

    def rss():
        last[0] = next(it, last[0])
        return last[0]

    monkeypatch.setattr(memory, "rss", rss)


def test_the_poll_collects_when_the_process_has_grown(engine, monkeypatch):
    collected: list[int] = []
    monkeypatch.setattr(memory.gc, "collect", lambda generation=2: collected.append(generation) or 0)
    step = memory.QUERY_COLLECT_STEP
    # the first poll pauses and sets the mark; the next is at it; the third
    # is past it (and the collection reads RSS again)
    _scripted_rss(monkeypatch, [100, 100 + step, 102 + step, 102 + step])
    monkeypatch.setattr(memory, "_limit", 0)
    engine.once_text(f"spin({4 * memory.POLL_INFERENCES})")
    assert collected == [0]


def test_the_poll_collects_before_the_budget_is_reported(engine, monkeypatch):
    collected: list[int] = []
    monkeypatch.setattr(memory.gc, "collect", lambda generation=2: collected.append(generation) or 0)
    monkeypatch.setattr(memory, "_limit", 1000)
    # over the budget, and still over after the collection: the error
    _scripted_rss(monkeypatch, [2000, 2000])
    with pytest.raises(PrologError, match="memory"):
        engine.once_text(f"spin({2 * memory.POLL_INFERENCES})")
    assert collected == [2]
    # over the budget, under it after the collection: the query goes on
    collected.clear()
    _scripted_rss(monkeypatch, [2000, 500, 500, 500])
    assert engine.once_text(f"spin({3 * memory.POLL_INFERENCES})") is not None
    assert collected == [2]


def test_no_collection_when_the_collector_was_not_paused_by_the_query(engine, monkeypatch):
    collected: list[int] = []
    monkeypatch.setattr(memory.gc, "collect", lambda generation=2: collected.append(generation) or 0)
    monkeypatch.setattr(memory, "_limit", 0)
    _scripted_rss(monkeypatch, [1, 10 * memory.QUERY_COLLECT_STEP, 20 * memory.QUERY_COLLECT_STEP])
    gc.disable()
    try:
        engine.once_text(f"spin({3 * memory.POLL_INFERENCES})")
    finally:
        gc.enable()
    assert collected == []


def test_terms_a_query_keeps_are_freed_when_it_ends(engine):
    """Reference counting frees what the query made (the collector never
    ran during it): nothing of it is left for a collection to find."""
    engine.consult_text("build(0, []) :- !.\nbuild(N, [f(N, _)|T]) :- N1 is N - 1, build(N1, T).\n")
    gc.collect()
    engine.once_text("build(50000, L), length(L, _)")
    assert gc.collect() == 0
