"""`recall episodes list|show|forget|export|import`, the episodes as frames in
`recall query` and the top level, and the export read back as data."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.episodes import EpisodeImportError, export_text, memory, read_export
from recall.kb.episodes.store import EpisodeStore, Record
from recall.lang import read_term

ROOT = Path(__file__).parents[2]
TRAINING = ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"


def recall(*args, env=None):
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          timeout=600, cwd=ROOT, env={**os.environ, **(env or {})})


@pytest.fixture(scope="module")
def learned_twice(tmp_path_factory):
    """A store where the Fig. 5 demonstration was learned twice."""
    store = tmp_path_factory.mktemp("ep") / "e.sqlite"
    for _ in range(2):
        r = recall("learn", str(TRAINING), "--store", str(store), "--json")
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout)["episode"] == 1
    return store


def test_learning_twice_lists_one_episode_with_a_record_of_two(learned_twice):
    r = recall("episodes", "list", "--store", str(learned_twice), "--json")
    assert r.returncode == 0, r.stderr
    (e,) = json.loads(r.stdout)
    assert {"id", "failed_operation", "diagnosis", "skeleton_length", "uses", "successes"} <= set(e)
    assert e["id"] == 1 and e["learned"] == 2 and (e["uses"], e["successes"]) == (0, 0)
    assert e["failed_operation"].startswith("assemble(") and e["diagnosis"].startswith("defective_assembly(")
    assert e["diagnosis_class"] == "defective_assembly" and not e["retired"]
    # the Fig. 5 plan's 24 steps less its logistics: 3 disassemblies, 3 re-assemblies and the cross bar's,
    # with the picks and put-downs between them
    assert e["skeleton_length"] > 7
    text = recall("episodes", "list", "--store", str(learned_twice))
    assert text.returncode == 0 and "assemble/7" in text.stdout and "defective_assembly/4" in text.stdout


def test_show_prints_the_episode_s_frame_and_query_sees_it(learned_twice):
    r = recall("episodes", "show", "1", "--store", str(learned_twice))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "Frame: episode_1 {" and lines[1] == "isa: failure_recovery_episode"
    for slot in ("failed_operation: assemble(", "diagnosis: defective_assembly(", "skeleton: [", "learned: 2",
                 "retrieved: 0", "worked: 0", "last_used: never", "status: active"):
        assert any(line.startswith(slot) for line in lines), slot
    q = recall("query", "show_frame(episode_1)", "--store", str(learned_twice))
    assert q.returncode == 0 and q.stdout.startswith(r.stdout.rstrip("\n"))
    env = recall("query", "get_value(episode_1, learned, N)", env={"RECALL_STORE": str(learned_twice)})
    assert env.returncode == 0 and env.stdout.strip() == "N = 2."
    none = recall("query", "is_frame(episode_1)", env={"RECALL_STORE": ""})
    assert none.returncode == 1
    top = subprocess.run([sys.executable, "-m", "recall.repl.cli", "repl", "-q", "--store", str(learned_twice)],
                         input="get_value(episode_1, diagnosis_class, C).\n", capture_output=True, text=True,
                         timeout=600, cwd=ROOT)
    assert "C = defective_assembly" in top.stdout, top.stderr


def test_show_and_forget_of_an_unknown_id_are_exit_2_and_change_nothing(learned_twice, tmp_path):
    before = learned_twice.read_bytes()
    for action in ("show", "forget"):
        r = recall("episodes", action, "7", "--store", str(learned_twice))
        assert r.returncode == 2 and "no episode 7" in r.stderr and r.stdout == ""
    assert learned_twice.read_bytes() == before
    missing = tmp_path / "none.sqlite"
    r = recall("episodes", "forget", "1", "--store", str(missing))
    assert r.returncode == 2 and not missing.exists()


def test_forget_deletes_the_episode(tmp_path):
    store = tmp_path / "e.sqlite"
    assert recall("learn", str(TRAINING), "--store", str(store)).returncode == 0
    r = recall("episodes", "forget", "1", "--store", str(store), "--json")
    assert r.returncode == 0 and json.loads(r.stdout) == {"forgotten": 1, "store": str(store)}
    assert json.loads(recall("episodes", "list", "--store", str(store), "--json").stdout) == []


def test_export_then_import_gives_the_same_episodes_and_importing_again_changes_nothing(learned_twice, tmp_path):
    out = tmp_path / "episodes.kb"
    r = recall("episodes", "export", str(out), "--store", str(learned_twice))
    assert r.returncode == 0, r.stderr
    fresh = tmp_path / "fresh.sqlite"
    r = recall("episodes", "import", str(out), "--store", str(fresh), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["imported"] == [{"id": 1, "merged": None}]
    again = recall("episodes", "export", "-", "--store", str(fresh)).stdout
    assert again.splitlines()[1:] == out.read_text().splitlines()[1:]     # the header names the store
    r = recall("episodes", "import", str(out), "--store", str(fresh), "--json")
    assert json.loads(r.stdout)["imported"] == [{"id": 1, "merged": "same"}]
    assert recall("episodes", "export", "-", "--store", str(fresh)).stdout == again


BAD = [
    (":- halt(3).\n", 1, "a directive is not allowed"),
    ("stored_episode(1, x, y, z) :- true.\n", 1, "a rule is not allowed"),
    ("\n\nstored_episode(1, failure_recovery_episode(f(a), d, [).\n", 3, "syntax error"),
    ("other(1).\n", 1, "only facts of stored_episode/4"),
    ("stored_episode(1, failure_recovery_episode(fly(X), d(X), []), details([], [], []), "
     "record(none, 1, 0, 0, 0, none, none)).\n", 1, "unknown operator fly/1"),
    ("stored_episode(1, failure_recovery_episode(feed_part(F, O, P), feeder_jam(F), [[teleport(O), []]]), "
     "details([], [], []), record(none, 1, 0, 0, 0, none, none)).\n", 1, "teleport"),
    ("stored_episode(1, failure_recovery_episode(feed_part(F, O, P), feeder_jam(F), []), details([], [], []), "
     "record(none, -1, 0, 0, 0, none, none)).\n", 1, "record(Source"),
]


@pytest.mark.parametrize("text, line, says", BAD)
def test_a_bad_import_is_exit_2_with_file_and_line_and_the_store_unchanged(tmp_path, text, line, says):
    bad = tmp_path / "bad.kb"
    bad.write_text(text)
    store = tmp_path / "s.sqlite"
    assert recall("learn", str(TRAINING), "--store", str(store)).returncode == 0
    before = store.read_bytes()
    r = recall("episodes", "import", str(bad), "--store", str(store))
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert f"{bad}:{line}" in r.stderr and says in r.stderr and "Traceback" not in r.stderr
    assert store.read_bytes() == before
    fresh = tmp_path / "never.sqlite"
    assert recall("episodes", "import", str(bad), "--store", str(fresh)).returncode == 2 and not fresh.exists()


def test_a_bad_episode_after_good_ones_stores_none_of_them(learned_twice, tmp_path):
    good = tmp_path / "good.kb"
    assert recall("episodes", "export", str(good), "--store", str(learned_twice)).returncode == 0
    bad = tmp_path / "bad.kb"
    bad.write_text(good.read_text() + BAD[4][0])
    store = tmp_path / "s.sqlite"
    r = recall("episodes", "import", str(bad), "--store", str(store))
    n = len(good.read_text().splitlines()) + 1
    assert r.returncode == 2 and f"{bad}:{n}:" in r.stderr and not store.exists()


# -- the round trip, as a property ------------------------------------------------------------------

@pytest.fixture(scope="module")
def domain():
    from recall.kb.episodes import episode_engine
    from recall.kb.planning import domain_for
    from recall.kb.supervision import supervisor_engine
    return domain_for(supervisor_engine(episode_engine()))


ARGS = ["scara", "gp_1", "sp1", "'obj_#2'", "X", "Y", "Z", "[a, 'B c']", "f(X)"]
STEPS = ["pick(X)", "place(Y)", "assemble(X, Y)", "disassemble(Z, sp1)", "repair(gp_1)"]


@st.composite
def episode_texts(draw):
    r, t, o, c, p, prod, fix = (draw(st.sampled_from(ARGS)) for _ in range(7))
    steps = draw(st.lists(st.sampled_from(STEPS), max_size=4))
    feats = draw(st.lists(st.sampled_from(["object_type(X, side_plate)", "in_contact_with(Y, Z)"]), max_size=2))
    skeleton = ", ".join(f"[{s}, [{', '.join(feats)}]]" for s in steps)
    info = draw(st.sampled_from(["[]", "[part_tool(P, T)]"]))
    return (f"e(assemble({r}, {t}, {o}, {c}, {p}, {prod}, {fix}), defective_assembly(X, {c}, {prod}, {fix}), "
            f"[{skeleton}], details({info}, [], []))")


records = st.builds(lambda n, w, f, lu, ret, src: (Record(n, w + f, w, f, lu, ret), src),
                    st.integers(1, 5), st.integers(0, 5), st.integers(0, 5),
                    st.one_of(st.none(), st.floats(0, 2e9)), st.one_of(st.none(), st.floats(0, 2e9)),
                    st.one_of(st.none(), st.sampled_from(["planner", "fig4 demo.kb", "it's"])))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(episode_texts(), records), min_size=1, max_size=5))
def test_export_then_import_is_the_identity_on_the_episodes_and_their_records(domain, tmp_path_factory, items):
    d = tmp_path_factory.mktemp("rt")
    with EpisodeStore(d / "a.sqlite") as a:
        a.import_episodes([(*read_term(t)[0].args, src, rec) for t, (rec, src) in items])
        first = list(a.all())
    path = d / "export.kb"
    path.write_text(export_text(first, "a"))
    read = read_export(str(path), domain)
    with EpisodeStore(d / "b.sqlite") as b:
        done = b.import_episodes(read)
        assert all(how is None for _, how in done)
        second = list(b.all())
    assert len(second) == len(first)
    for x, y in zip(first, second):
        assert memory.relation(memory.comparable(x.fop, x.fdg, x.skeleton, x.details),
                               memory.comparable(y.fop, y.fdg, y.skeleton, y.details)) == "same"
        assert (x.record, x.source) == (y.record, y.source)
    # and importing the export into the store it came from changes nothing
    with EpisodeStore(d / "a.sqlite") as a:
        assert all(how == "same" for _, how in a.import_episodes(read))
        assert [e.record for e in a.all()] == [e.record for e in first]


def test_read_export_refuses_what_is_not_an_export(tmp_path, domain):
    path = tmp_path / "x.kb"
    path.write_text("Frame: episode_1 {\nisa: failure_recovery_episode\n}\n")
    with pytest.raises(EpisodeImportError, match=r"x\.kb:1: a frame is not allowed"):
        read_export(str(path), domain)
