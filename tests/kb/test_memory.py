"""The episode store: retrieval by unification, most specific first; crash safety."""
import os
import signal
import subprocess
import sys
import textwrap

import pytest

from recall.kb.memory import EpisodeStore, StoreError
from recall.lang import Engine, read_term
from recall.lang.writer import writeq


def term(text):
    return read_term(text)[0]


def episode(text):
    t = term(text)
    return t.args


@pytest.fixture
def store(tmp_path):
    with EpisodeStore(tmp_path / "episodes.sqlite") as s:
        yield s


def test_round_trip_keeps_shared_variables(store):
    fop, fdg, skel, details = episode(
        "e(assemble(R,T,O2,C2,P,Prod,F), defective_assembly(O1,C1,Prod,F), [[place(O2),[]],[pick(X),[object_type(X,P)]]], [])")
    store.add(fop, fdg, skel, details)
    (got,) = list(store.all())
    assert writeq(got.skeleton).count("_") > 0
    e = Engine()
    found = store.retrieve(e, term("assemble(scara,gp_2,o76,cb1,cross_bar,cranfield,fix_1)"),
                           term("defective_assembly(o66,sp1,cranfield,fix_1)"))
    assert found is not None
    assert writeq(found.skeleton).startswith("[[place(o76),[]],[pick(")
    assert "object_type(_" in writeq(found.skeleton) and "cross_bar" in writeq(found.skeleton)


def test_most_specific_first_and_no_match(store):
    general = episode("e(assemble(R,T,O2,C2,P,Prod,F), defective_assembly(O1,C1,Prod,F), [general], [])")
    special = episode("e(assemble(R,T,O2,cb1,P,Prod,F), defective_assembly(O1,sp1,Prod,F), [special], [])")
    other = episode("e(pick(R,T,O), tool_breakdown(T), [other], [])")
    store.add(*general)
    store.add(*special)
    store.add(*other)
    e = Engine()
    fop = term("assemble(scara,gp_2,o76,cb1,cross_bar,cranfield,fix_1)")
    assert writeq(store.retrieve(e, fop, term("defective_assembly(o66,sp1,cranfield,fix_1)")).skeleton) == "[special]"
    e.undo_to(0)
    assert writeq(store.retrieve(e, fop, term("defective_assembly(o66,peg1,cranfield,fix_1)")).skeleton) == "[general]"
    e.undo_to(0)
    assert store.retrieve(e, fop, term("tool_breakdown(gp_2)")) is None


def test_thousands_of_episodes_retrieve_through_the_index(store):
    batch = []
    for i in range(3000):
        batch.append(episode(f"e(op{i % 50}(A,B), diag{i % 7}(A), [s{i}], [])") + (None,))
    store.add_many([(a, b, c, d, s) for a, b, c, d, s in batch])
    plan = store.conn.execute("EXPLAIN QUERY PLAN SELECT id FROM episodes WHERE fop_name=? AND fop_arity=?"
                              " AND fdg_name=? AND fdg_arity=?", ("op3", 2, "diag3", 1)).fetchall()
    assert "episodes_key" in " ".join(str(r) for r in plan)
    e = Engine()
    found = store.retrieve(e, term("op3(x, y)"), term("diag3(x)"))
    assert found is not None and writeq(found.skeleton) == "[s2803]"      # newest among equals


def test_a_killed_writer_leaves_the_store_intact(tmp_path):
    path = tmp_path / "episodes.sqlite"
    with EpisodeStore(path) as s:
        s.add(*episode("e(a(X), b(X), [kept], [])"))
    writer = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {os.getcwd()!r})
        from recall.kb.memory import EpisodeStore
        from recall.lang import read_term
        s = EpisodeStore({str(path)!r})
        cur = s.conn.cursor()
        cur.execute("BEGIN IMMEDIATE")
        for i in range(100000):
            cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity, term, source, created)"
                        " VALUES ('a', 1, 'b', 1, 0, 'episode(a(X),b(X),[half],[])', NULL, 0)")
            if i == 500:
                print("writing", flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", writer], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    # a concurrent reader is not blocked and sees only committed episodes
    with EpisodeStore(path) as reader:
        assert reader.count() == 1
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with EpisodeStore(path) as s:
        assert [writeq(x.skeleton) for x in s.all()] == ["[kept]"]
        s.add(*episode("e(a(X), b(X), [after], [])"))
        assert s.count() == 2


def test_unopenable_store_is_a_clear_error(tmp_path):
    bad = tmp_path / "dir"
    bad.mkdir()
    with pytest.raises(StoreError) as info:
        EpisodeStore(bad)
    assert str(bad) in str(info.value)
