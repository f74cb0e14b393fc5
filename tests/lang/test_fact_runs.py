"""Runs of ground facts are added in one pass (lang.consult._fact_run,
Pred.extend): the database is the one the clause-by-clause loop builds --
the same clauses in the same order, the same first-argument buckets and
argument indexes, the same warnings -- whatever the text mixes in; and a
big fact file's objects are frozen out of the cyclic collector."""
from __future__ import annotations

import gc
import io
import re

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.lang import Engine, consult
from recall.lang.writer import writeq

from .test_fact_reader import item_shape

KEYS = st.sampled_from(["a", "b", "c", "1", "2.0", "f(x)", "[]", "'q r'", "\"s\""])
FACT = st.tuples(st.sampled_from(["p", "q", "r"]), KEYS, KEYS).map(lambda t: f"{t[0]}({t[1]}, {t[2]}).")
OTHER = st.sampled_from(["p(X, a).", "q(b, Y) :- true.", "p(c, d) :- q(c, d).", ":- multifile(p/2).",
                         "r(X, Y) :- X = Y.", "atom(x).", "call(1).", "s.", "p(1, X) :- X = 2.",
                         ":- dynamic(r/2).", "r(g(Z), Z)."])
TEXTS = st.lists(st.lists(st.one_of(FACT, FACT, FACT, OTHER), max_size=30).map("\n".join), min_size=1, max_size=3)


def database(texts: list[str], monkeypatch, bulk: bool, probe: bool) -> tuple:
    with monkeypatch.context() as m:
        if not bulk:
            m.setattr(consult, "_fact_run", lambda engine, items, start, *rest: start)
        e = Engine()
        e.out = e.err = io.StringIO()
        warned: list[str] = []
        e.warn = warned.append
        for k, text in enumerate(texts):
            e.consult_text(text, f"t{k}.pl")
            if probe:                   # a call that builds the argument indexes kept up to date next
                list(e.solve_text("catch(p(_, a), _, true)"))
                list(e.solve_text("catch(q(_, b), _, true)"))
        out = []
        for key in sorted(k for k in e.preds if k[0] in "pqrs"):
            pred = e.preds[key]
            out.append((key, [writeq(c.head) for c in pred.clauses],
                        sorted((repr(k), [writeq(c.head) for c in b]) for k, b in pred.index.items()),
                        [writeq(c.head) for c in pred.var_clauses],
                        sorted((j, repr(ix) if type(ix) is int else
                                sorted((repr(k), [writeq(c.head) for c in b]) for k, b in ix[0].items()))
                               for j, ix in pred.arg_indexes.items()), pred.source))
        answers = [re.sub(r"_\w+", "_", writeq(s["X"]) + writeq(s["Y"]))
                   for s in e.solve_text("catch(p(X, Y), _, fail)")]
        return out, warned, answers


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(TEXTS, st.booleans())
def test_a_run_of_facts_makes_the_database_the_loop_makes(monkeypatch, texts, probe):
    assert database(texts, monkeypatch, True, probe) == database(texts, monkeypatch, False, probe)


RUNS = st.lists(st.tuples(st.one_of(FACT, OTHER), st.integers(1, 12)), max_size=8).map(
    lambda parts: "\n".join(clause for clause, times in parts for _ in range(times)))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(RUNS, min_size=1, max_size=2), st.booleans())
def test_a_warm_consult_of_kept_runs_makes_the_same_database(tmp_path_factory, monkeypatch, texts, probe):
    """The parse cache keeps runs of 8 or more facts as FactRuns; a warm
    consult adds them whole, or clause by clause where the predicate refuses."""
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    cold = database(texts, monkeypatch, True, probe)
    warm = database(texts, monkeypatch, True, probe)
    assert warm == cold == database(texts, monkeypatch, False, probe)


def test_a_kept_run_is_one_record_and_reads_back_as_its_clauses(tmp_path, monkeypatch):
    from recall.lang import parse_cache
    from recall.lang.operators import STANDARD
    from recall.lang.reader import Clause, FactRun, read_items
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    text = "".join(f"e({i}, n{i}).\n" for i in range(20)) + "p(X) :- e(X, _).\n" + "atom(x).\n" * 9
    first = parse_cache.cached_read(read_items, text, "t.pl", STANDARD.copy(), {}, None)
    kept = parse_cache.cached_read(read_items, text, "t.pl", STANDARD.copy(), {}, None)
    assert [type(i) for i in kept] == [FactRun, Clause, FactRun]
    again = parse_cache.cached_read(read_items, text, "t.pl", STANDARD.copy(), {}, None, consulting=False)
    assert [item_shape(i) for i in again] == [item_shape(i) for i in first]
    assert all(i.ground for i in again[:20]) and not again[20].ground
    e = Engine()
    e.out = e.err = io.StringIO()
    warned: list[str] = []
    e.warn = warned.append
    e.consult_text(text, "t.pl")
    assert len(warned) == 9 and all("No permission to modify static_procedure `atom/1'" in w for w in warned)
    assert [s["X"] for s in e.solve_text("p(X)")] == list(range(20))


def test_a_big_fact_file_is_frozen_out_of_the_collector():
    before = gc.get_freeze_count()
    e = Engine()
    e.consult_text("".join(f"fact({i}, [a{i}, b], g(h{i}, {i}.5), 'x y').\n" for i in range(40_000)), "big.pl")
    assert gc.get_freeze_count() > before + 200_000
    frozen = gc.get_freeze_count()
    e.consult_text("small(1).\nsmall(2).\n", "small.pl")
    assert gc.get_freeze_count() <= frozen          # nothing more frozen (some freed)
    assert [s["N"] for s in e.solve_text("fact(39999, _, g(H, N), _)")] == [39999.5]
    gc.unfreeze()
