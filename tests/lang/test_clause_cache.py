"""A consulted text's compiled clauses are kept beside its parse (issue 22):
a warm consult takes them instead of compiling, answers the same, and an
entry that is corrupt, forged or does not fit is noted and compiled again."""
import io
import pickle

import pytest

from recall.lang import Engine, clause_cache, compile, machine
from recall.lang import cache_dir as cache
from recall.lang.writer import writeq

TEXT = """\
:- dynamic(seen/1).
edge(a, b). edge(b, c). edge(c, d).
path(X, Y) :- edge(X, Y).
path(X, Y) :- edge(X, Z), path(Z, Y).
bad :- 1.
count(N) :- findall(Y, path(a, Y), Ys), length(Ys, N).
"""


@pytest.fixture
def where(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    Engine()                                    # the library's own entry, made first
    LIBRARY[:] = sorted((tmp_path / "cache").glob("compiled-*.bin"))
    return tmp_path / "cache"


def consult(text=TEXT):
    e = Engine()
    e.out = e.err = io.StringIO()
    warned = []
    e.warn = warned.append
    e.consult_text(text, "t.pl")
    return e, warned


def answers(e):
    return [writeq(s["Y"]) for s in e.solve_text("path(a, Y)")], [s["N"] for s in e.solve_text("count(N)")]


LIBRARY: list = []


def entries(where):
    """The entries made for the texts of a test (not the library's)."""
    return sorted(set(where.glob("compiled-*.bin")) - set(LIBRARY))


def test_a_warm_consult_takes_the_kept_clauses_and_answers_the_same(where, monkeypatch):
    cold, cold_warned = consult()
    assert len(entries(where)) == 1
    calls = []
    real = compile.compile_clause
    monkeypatch.setattr(machine, "compile_clause", lambda *a: calls.append(a) or real(*a))
    warm, warm_warned = consult()
    assert answers(warm) == answers(cold) == (["b", "c", "d"], [3])
    # Only the clause that does not compile is compiled again: the ground
    # facts the fast path read are their own compiled heads (lang.consult._fact_run).
    compiled_again = sorted(writeq(a[0]) for a in calls if a[1] == "t.pl")
    assert compiled_again == ["bad:-1"]
    assert len(cold_warned) == len(warm_warned) == 1 and "callable" in warm_warned[0]
    assert warm.preds[("path", 2)].clauses[0].line == 3 and warm.preds[("path", 2)].source == "t.pl"


def test_a_text_of_ground_facts_keeps_no_entry(where):
    consult("p(1). p(a, f(b)). q([1, 2, 3]).\n")
    assert entries(where) == []


def test_a_forged_entry_is_not_unpickled(where, capsys, tmp_path):
    consult()
    [path] = entries(where)
    marker = tmp_path / "ran"

    class Plant:
        def __reduce__(self):
            return (open, (str(marker), "w"))

    data = path.read_bytes()
    fmt = data[:data.index(b"\n") + 1]
    path.write_bytes(fmt + data[len(fmt):len(fmt) + 32] + pickle.dumps([Plant()]))
    e, _ = consult()
    assert not marker.exists()
    assert "corrupt or stale" in capsys.readouterr().err
    assert answers(e) == (["b", "c", "d"], [3])


@pytest.mark.parametrize("entry", [[], [None], "x", [("k", 1, 2, 3)] * 7, [(("p", 2), 1, (), -1)] * 7])
def test_an_entry_that_does_not_fit_its_text_is_compiled_again(where, capsys, entry):
    consult()
    [path] = entries(where)
    cache.write_entry(path, clause_cache.FORMAT, pickle.dumps(entry))
    e, _ = consult()
    assert "corrupt or stale" in capsys.readouterr().err
    assert answers(e) == (["b", "c", "d"], [3])
    e, _ = consult()                                 # rewritten: the next consult takes it
    assert "corrupt or stale" not in capsys.readouterr().err


def test_without_a_cache_nothing_is_kept(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setenv("RECALL_NO_CACHE", "1")
    e, _ = consult()
    assert answers(e) == (["b", "c", "d"], [3])
    assert not (tmp_path / "cache").exists()
