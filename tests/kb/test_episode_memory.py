"""The episode store's memory organization: records, merging of equivalent
episodes, retirement, and the schema migration that added the records."""
from __future__ import annotations

import shutil
import sqlite3
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from recall.kb.episodes import memory
from recall.kb.episodes.store import RETIRE_AFTER, EpisodeStore
from recall.lang import Engine, read_term
from recall.lang.writer import writeq

ROOT = Path(__file__).parents[2]
CAMPAIGN_STORE = ROOT / "tests" / "data" / "episodes_campaign_k3_seed3.sqlite"


def parts(text: str) -> tuple:
    """(fop, fdg, skeleton, details) of `e(FOp, FDg, Skeleton, Details)`, one read (shared variables)."""
    return read_term(text)[0].args


def version(path: Path) -> int:
    c = sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True)
    try:
        return c.execute("PRAGMA user_version").fetchone()[0]
    finally:
        c.close()


@pytest.fixture
def store(tmp_path):
    with EpisodeStore(tmp_path / "s.sqlite") as s:
        yield s


# -- merging --------------------------------------------------------------------------------

def test_learning_the_same_recovery_twice_leaves_one_episode_learned_twice(tmp_path):
    from recall.kb.episodes.service import learn_into, situation_from_file
    _, domain, situation = situation_from_file(str(ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"))
    with EpisodeStore(tmp_path / "s.sqlite") as s:
        _, first, how1 = learn_into(domain, situation, s)
        _, second, how2 = learn_into(domain, situation, s)
        assert (how1, how2) == (None, "same") and first == second
        assert s.count() == 1 and s.get(first).record.learned == 2


def test_equal_up_to_renaming_is_merged_and_a_different_skeleton_is_not(store):
    a = store.learn(*parts("e(f(X, Y), d(X), [[pick(Y), []]], details([], [], []))"))
    b = store.learn(*parts("e(f(P, Q), d(P), [[pick(Q), []]], details([], [], []))"))
    c = store.learn(*parts("e(f(P, Q), d(P), [[pick(P), []]], details([], [], []))"))
    assert a == (1, None) and b == (1, "same") and c == (2, None)
    assert store.count() == 2


def test_the_more_general_episode_is_kept_whichever_comes_first(store):
    # a specific one, then one that covers it: the general one takes its place (id and record kept)
    eid, _ = store.learn(*parts("e(f(a, Y), d(a), [[pick(Y), []]], details([], [], []))"))
    store.record_uses([eid], eid)
    assert store.learn(*parts("e(f(X, Y), d(X), [[pick(Y), []]], details([], [], []))")) == (eid, "specific")
    (kept,) = store.all()
    assert writeq(kept.fop).startswith("f(_") and kept.record.learned == 2 and kept.record.worked == 1
    # a specific one after the general one: merged into it
    assert store.learn(*parts("e(f(b, c), d(b), [[pick(c), []]], details([], [], []))")) == (eid, "general")
    assert store.count() == 1 and store.get(eid).record.learned == 3


def test_one_general_episode_merges_every_stored_one_it_covers(store):
    for obj in ("a", "b", "c"):
        store.learn(*parts(f"e(f({obj}, Y), d({obj}), [[pick(Y), []]], details([], [], []))"))
    store.record_uses([2], 2)
    store.record_uses([3], None)
    eid, how = store.learn(*parts("e(f(X, Y), d(X), [[pick(Y), []]], details([], [], []))"))
    assert (eid, how) == (1, "specific") and store.count() == 1
    r = store.get(1).record
    assert (r.learned, r.retrieved, r.worked, r.failed_in_row) == (4, 2, 1, 0)


def test_the_info_facts_take_part_in_the_comparison(store):
    store.learn(*parts("e(f(X), d(X), [[pick(X), []]], details([part_tool(X, gp_1)], [], []))"))
    assert store.learn(*parts("e(f(X), d(X), [[pick(X), []]], details([part_tool(X, gp_2)], [], []))"))[1] is None
    assert store.count() == 2


# -- properties of the comparison and the merge ------------------------------------------------

ATOMS = ["a", "b", "gp_1"]


@st.composite
def terms(draw, depth: int = 2) -> str:
    if depth == 0 or draw(st.booleans()):
        return draw(st.sampled_from(ATOMS + ["X", "Y", "Z", "1"]))
    args = draw(st.lists(terms(depth=depth - 1), min_size=1, max_size=3))
    return f"{draw(st.sampled_from(['f', 'g']))}({', '.join(args)})"


@st.composite
def episodes(draw) -> str:
    fop, fdg, step = draw(terms()), draw(terms()), draw(terms())
    return f"e(op({fop}), dg({fdg}), [[pick({step}), []]], details([], [], []))"


def renamed(text: str) -> str:
    return text.replace("X", "Q1").replace("Y", "Q2").replace("Z", "Q3")


@settings(max_examples=60, deadline=None)
@given(episodes())
def test_an_episode_is_the_same_as_its_renaming_and_as_general_as_its_instances(text):
    a, b = memory.comparable(*parts(text)), memory.comparable(*parts(renamed(text)))
    assert memory.relation(a, b) == "same"
    ground = memory.comparable(*parts(text.replace("X", "a").replace("Y", "b").replace("Z", "f(a)")))
    assert memory.relation(a, ground) in ("same", "general")
    assert memory.relation(ground, a) in ("same", "specific")


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(episodes(), min_size=1, max_size=6))
@example(["e(op(a), dg(a), [[pick(f(f(a))), []]], details([], [], []))",       # two absorbed by the third
          "e(op(a), dg(a), [[pick(a), []]], details([], [], []))",
          "e(op(a), dg(a), [[pick(X), []]], details([], [], []))"])
def test_learning_again_what_was_learned_changes_no_episode(tmp_path_factory, texts):
    with EpisodeStore(tmp_path_factory.mktemp("m") / "s.sqlite") as s:
        ids = [s.learn(*parts(t))[0] for t in texts]
        stored = {e.id: memory.comparable(e.fop, e.fdg, e.skeleton, e.details) for e in s.all()}
        # no two stored episodes are equivalent
        kept = [memory.comparable(e.fop, e.fdg, e.skeleton, e.details) for e in s.all()]
        assert all(memory.relation(x, y) is None for i, x in enumerate(kept) for y in kept[i + 1:])
        again = [s.learn(*parts(renamed(t))) for t in texts]
        assert all(how in ("same", "general") for _, how in again)
        after = {e.id: memory.comparable(e.fop, e.fdg, e.skeleton, e.details) for e in s.all()}
        assert after.keys() == stored.keys()
        assert all(memory.relation(after[k], stored[k]) == "same" for k in after)
        # an id a first learning returned may since have been absorbed by a
        # more general episode learned after it (pick(a), then pick(X)): the
        # ids that stand are the stored ones, and learning again returns them
        assert set(ids) >= set(stored) and {i for i, _ in again} <= set(stored) and len(stored) == s.count()


# -- the record and retirement -----------------------------------------------------------------

def test_uses_and_successes_are_recorded_and_repeated_failures_retire(store):
    eid, _ = store.learn(*parts("e(f(X), d(X), [[pick(X), []]], details([], [], []))"))
    engine = Engine()
    fop, fdg = read_term("k(f(a), d(a))")[0].args
    assert store.record_uses([eid], eid, now=10.0) == []
    r = store.get(eid).record
    assert (r.retrieved, r.worked, r.failed_in_row, r.last_used, r.retired) == (1, 1, 0, 10.0, None)
    for k in range(RETIRE_AFTER - 1):
        assert store.record_uses([eid], None, now=20.0 + k) == []
    assert [e.id for e in store.matching(engine, fop, fdg)] == [eid]
    assert store.record_uses([eid], None, now=30.0) == [eid]
    r = store.get(eid).record
    assert (r.retrieved, r.worked, r.failed_in_row, r.retired) == (RETIRE_AFTER + 1, 1, RETIRE_AFTER, 30.0)
    # retired: no longer retrieved, still listed
    assert store.matching(engine, fop, fdg) == [] and [e.id for e in store.all()] == [eid]
    assert store.of_failed_op(engine, fop, {("d", 1)}) == []
    # learned again: in use again
    assert store.learn(*parts("e(f(Y), d(Y), [[pick(Y), []]], details([], [], []))")) == (eid, "same")
    r = store.get(eid).record
    assert (r.learned, r.failed_in_row, r.retired) == (2, 0, None)
    assert [e.id for e in store.matching(engine, fop, fdg)] == [eid]


def test_a_success_resets_the_failures_in_a_row(store):
    eid, _ = store.learn(*parts("e(f(X), d(X), [], details([], [], []))"))
    for _ in range(RETIRE_AFTER - 1):
        store.record_uses([eid], None)
    store.record_uses([eid], eid)
    for _ in range(RETIRE_AFTER - 1):
        store.record_uses([eid], None)
    assert store.get(eid).record.retired is None


def test_forget_deletes_one_episode(store):
    eid, _ = store.learn(*parts("e(f(X), d(X), [], details([], [], []))"))
    assert store.forget(eid) and not store.forget(eid) and store.count() == 0


# -- the schema migration ------------------------------------------------------------------------

def test_the_committed_version_1_campaign_store_is_read_then_migrated_forward(tmp_path):
    path = tmp_path / "campaign.sqlite"
    shutil.copy(CAMPAIGN_STORE, path)
    assert version(path) == 1
    before = terms_of(path)
    with EpisodeStore(path, readonly=True) as s:
        assert len(list(s.all())) == len(before) == 12
        assert all(e.record.learned == 1 and e.record.retrieved == 0 for e in s.all())
    assert version(path) == 1                       # reading migrates nothing
    with EpisodeStore(path) as s:
        first = before[0][0]
        s.record_uses([first], first)
    assert version(path) == 2 and terms_of(path) == before
    with EpisodeStore(path, readonly=True) as s:
        assert s.get(first).record.worked == 1 and s.count() == 12


def terms_of(path: Path) -> list[tuple]:
    c = sqlite3.connect(path)
    try:
        return c.execute("SELECT id, term, source, created FROM episodes ORDER BY id").fetchall()
    finally:
        c.close()


# -- the supervisor keeps the record ---------------------------------------------------------------

def test_a_supervised_recovery_from_an_episode_is_recorded_as_a_use_that_worked(tmp_path):
    from supervisor_support import cell, wiring

    from recall.kb.supervision.demonstrators import NoDemonstrator, PlannerDemonstrator
    from recall.kb.supervision.supervisor import Supervisor
    with EpisodeStore(tmp_path / "s.sqlite") as s:
        first = Supervisor(cell(["jam:feeder_sp"], seed=6), engine=wiring().engine, store=s,
                           demonstrator=PlannerDemonstrator()).run()
        (f,) = first.failures
        assert f.learned_episode == 1 and f.retrieved_by is None
        assert s.get(1).record.retrieved == 0
        again = Supervisor(cell(["jam:feeder_sp"], seed=7), engine=wiring().engine, store=s,
                           demonstrator=NoDemonstrator()).run()
        (g,) = again.failures
        assert again.completed and g.recovered_by == "episode" and g.episode == 1
        assert g.to_json()["retrieved_by"] == "key"
        r = s.get(1).record
        assert (r.learned, r.retrieved, r.worked, r.failed_in_row) == (1, 1, 1, 0) and r.last_used is not None


# -- the failure taxonomy and retrieval by it ------------------------------------------------------

def test_the_taxonomy_names_each_diagnosis_a_leaf_and_its_classes_nearest_first():
    from supervisor_support import wiring

    from recall.kb.episodes.failure_classes import taxonomy
    t = taxonomy(wiring().engine)
    term = read_term("defective_part(o)")[0]
    assert t.classes(term) == ["defective_part", "defective_material", "external_failure", "failure"]
    assert t.classes(read_term("unknown_object(o)")[0])[:2] == ["foreign_object", "workspace_obstruction"]
    nearest = t.nearest(term)
    assert nearest[0] == ("defective_material", {("defective_assembly", 4)})
    assert nearest[1][0] == "external_failure" and ("part_lost", 1) in nearest[1][1]
    assert all(c != "failure" for c, _ in nearest) and all(("defective_part", 1) not in f for _, f in nearest)
    # every class the diagnoser can name (its training labels) has a leaf
    for label in ("defective_assembly", "defective_part", "tool_failure", "arm_failure", "feeder_jam",
                  "feeder_empty", "part_lost", "unknown_object"):
        assert t.leaf_of_functor.get((label, 4 if label == "defective_assembly" else 1)), label
    assert t.unknown == ["unknown_failure", "failure"]


def _supervised(fault: str, store: EpisodeStore, demonstrator, seed: int = 6):
    from supervisor_support import cell, wiring

    from recall.kb.supervision.supervisor import Supervisor
    return Supervisor(cell([fault], seed=seed), engine=wiring().engine, store=store, demonstrator=demonstrator).run()


@pytest.mark.parametrize("trained, held_out", [
    ("jam:feeder_sp", ["empty:feeder_sp", "empty:feeder_cb"]),
    ("empty:feeder_cb", ["jam:feeder_cb", "jam:feeder_sp"]),
])
def test_a_held_out_family_is_recovered_from_its_sibling_s_episode(tmp_path, trained, held_out):
    """Trained on one feeder failure only; the other family, never met, is
    recovered from the sibling's episode (both are feeding failures: a
    repair of the feeder, then the feed again) with nobody to ask."""
    from recall.kb.supervision.demonstrators import NoDemonstrator, PlannerDemonstrator
    with EpisodeStore(tmp_path / "s.sqlite") as s:
        first = _supervised(trained, s, PlannerDemonstrator())
        assert first.failures[0].learned_episode == 1 and s.count() == 1
        for fault in held_out:
            r = _supervised(fault, s, NoDemonstrator())
            (f,) = r.failures
            assert f.diagnosis_class == fault.split(":")[0].replace("jam", "feeder_jam").replace("empty", "feeder_empty")
            assert r.completed and f.recovered_by == "episode" and f.episode == 1
            assert f.to_json()["retrieved_by"] == "taxonomy"
            assert f.diagnosis_classes[1:] == ["feeding_failure", "resource_failure", "failure"]
        assert s.count() == 1 and s.get(1).record.worked == len(held_out)


def test_a_key_match_comes_before_the_taxonomy_and_no_sibling_means_no_episode(tmp_path):
    from recall.kb.supervision.demonstrators import NoDemonstrator, PlannerDemonstrator
    with EpisodeStore(tmp_path / "s.sqlite") as s:
        _supervised("jam:feeder_sp", s, PlannerDemonstrator())
        _supervised("toolbreak:gp_3", s, PlannerDemonstrator())
        # its own family's episode: by the key
        (f,) = _supervised("jam:feeder_cb", s, NoDemonstrator()).failures
        assert f.retrieved_by == "key" and f.episode == 1
        # a failure of a class with no stored sibling (a lost part): nothing is
        # retrieved by the taxonomy, and with nobody to ask it stays unrecovered
        from supervisor_support import wiring

        from recall.kb.episodes.failure_classes import taxonomy_candidates
        engine = wiring().engine
        fop, dg = read_term("k(putdown_object(scara, gp_1, o), part_lost(o))")[0].args
        assert taxonomy_candidates(engine, s, fop, dg, 4) == []
        fop, dg = read_term("k(feed_part(feeder_sp, o, side_plate), feeder_empty(feeder_sp))")[0].args
        assert [(c, e.id) for c, e in taxonomy_candidates(engine, s, fop, dg, 4)] == [("feeding_failure", 1)]
