"""What makes the search cheap must not change its answers: the memoized
recovery estimate, incremental signatures, ground tasks kept on disk, and
the optimality a recovery claims."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.episodes import recovery
from recall.kb.episodes.recovery import RecoveryProblem, plan_recovery
from recall.kb.episodes.service import situation_from_file
from recall.kb.episodes.situations import goal_of
from recall.kb.load import load_engine
from recall.kb.planning.planner import domain_for, problem_of
from recall.kb.planning.search import best_first
from recall.kb.planning.task_cache import load_task, store_task, task_key

ROOT = Path(__file__).parents[2]
SITUATIONS = ROOT / "kb" / "situations"


@pytest.fixture(scope="module")
def problem():
    """Two pegs defective at once (one found at the inspection): much to undo, much to choose."""
    _, domain, s = situation_from_file(str(SITUATIONS / "fewer_pegs.kb"))
    return domain, s, RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))


def _walk(task, bits, choices):
    yield bits
    for c in choices:
        succ = task.successors(bits)
        if not succ:
            return
        k, child = succ[c % len(succ)]
        yield bits, k, child
        bits = child


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=60))
def test_memoized_estimate_equals_the_one_from_the_whole_state(problem, choices):
    """On random reachable states the estimate read part by part, through its
    memos, is the one computed from scratch with every part given the whole state."""
    _, _, p = problem
    est = p.estimate
    steps = _walk(p.task, p.start, choices)
    states = [next(steps)] + [child for _, _, child in steps]
    for bits in states:
        assert est.parts(bits) == est.from_scratch(bits)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=60))
def test_child_signature_equals_the_signature_from_scratch(problem, choices):
    _, _, p = problem
    task = p.task
    steps = _walk(task, p.start, choices)
    task.signature(next(steps))
    for parent, k, child in steps:
        incremental = task.child_signature(parent, k, child)
        task._sigs.pop(child)                   # computed again from the state alone
        task._vecs.pop(child)
        assert task.signature(child) == incremental


def test_memoized_estimate_on_every_state_near_the_failure(problem):
    """Every state within four steps of the failure state (the states a search meets first)."""
    _, _, p = problem
    est = p.estimate
    layer, seen = {p.start}, {p.start}
    for _ in range(4):
        layer = {c for bits in layer for _, c in p.task.successors(bits)} - seen
        seen |= layer
    assert len(seen) > 100
    for bits in sorted(seen):
        assert est.parts(bits) == est.from_scratch(bits)


def test_a_reachable_dead_end_keeps_its_reason(problem):
    """Memoized or not, a dead end says why (here: a state where every spare peg is used up)."""
    _, _, p = problem
    est = p.estimate
    for bits in {p.start} | {c for _, c in p.task.successors(p.start)}:
        value = est(bits)
        assert (value is None) == (est.reason is not None)


# ---------------------------------------------------------------------------
# optimality is claimed only when proved

def test_a_complete_a_star_plan_is_optimal(problem):
    domain, s, p = problem
    r = plan_recovery(domain, s.failure, s.failed_op, s.diagnosis, s.expected, guided=False,
                      replaced_types=goal_of(s, domain))
    exact = best_first(p.task, p.start, p.reached, lambda bits: 0, max_expansions=300_000)   # uniform cost
    assert r.solved and r.optimal and r.cost == exact.cost == r.length


def test_a_weighted_plan_is_optimal_only_if_its_cost_meets_a_bound(problem, monkeypatch):
    """With the A* round cut short, weighted A* finds the plan: optimal is
    claimed only when its cost meets the bound an A* round proved."""
    domain, s, p = problem
    exact = best_first(p.task, p.start, p.reached, p.estimate)
    monkeypatch.setattr(recovery, "FALLBACK", ((1.0, 0.0001), (3.0, 1.0)))
    r = plan_recovery(domain, s.failure, s.failed_op, s.diagnosis, s.expected, guided=False,
                      replaced_types=goal_of(s, domain))
    assert r.solved and r.solved_by == "fallback"
    assert not r.optimal or r.cost == exact.cost
    assert r.optimal == (r.cost <= r.initial_estimate)      # the only bound a cut A* round leaves here
    for n in (1, 10, 100):
        cut = best_first(p.task, p.start, p.reached, p.estimate, max_expansions=n)
        assert cut.solved or cut.lower_bound <= exact.cost


# ---------------------------------------------------------------------------
# ground tasks on disk

@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "tasks"


def _same(a, b):
    assert a.facts == b.facts and a.init == b.init and a.hidden == b.hidden and a.pool == b.pool
    assert [(o.text(), o.operator.name, o.pre, o.neg, o.nogoods, o.delete, o.add) for o in a.ops] == \
        [(o.text(), o.operator.name, o.pre, o.neg, o.nogoods, o.delete, o.add) for o in b.ops]


def test_a_kept_task_is_the_one_grounded(cache):
    engine = load_engine()
    domain = domain_for(engine)
    domain.disk_cache = True
    init, goal = problem_of(engine, domain, "cranfield")
    cold = domain.task(init, goal)
    kept = {p.stem for p in cache.glob("*.bin")}       # under its state, and under its family
    assert task_key(engine, init.facts, domain.new_objects(goal)) in kept and len(kept) == 2
    again = domain_for(load_engine())
    again.disk_cache = True
    warm = again.task(*problem_of(again.engine, again, "cranfield"))
    _same(cold, warm)
    assert all(o.operator is again.by_name[o.operator.name] for o in warm.ops)


def test_a_corrupt_task_entry_is_rebuilt_with_a_note(cache, capsys):
    engine = load_engine()
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    n = domain.new_objects(goal)
    key = task_key(engine, init.facts, n)
    task = domain.task(init, goal)
    store_task(key, task, domain.canon.positions)
    for other in cache.glob("*.bin"):                  # the family's entry would serve the state
        if other.stem != key:
            other.unlink()
    (entry,) = cache.glob("*.bin")
    data = bytearray(entry.read_bytes())
    data[-3] ^= 0xFF
    entry.write_bytes(bytes(data))
    assert load_task(key, domain.by_name) is None
    assert "corrupt" in capsys.readouterr().err
    domain2 = domain_for(load_engine())
    domain2.disk_cache = True
    _same(task, domain2.task(*problem_of(domain2.engine, domain2, "cranfield")))     # grounded again
    assert load_task(key, domain.by_name) is not None                               # and kept


def test_the_key_follows_the_kb_not_a_situation(cache, tmp_path):
    engine = load_engine()
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    base = task_key(engine, init.facts, 3)
    facts = tmp_path / "sit.kb"
    facts.write_text("failure_situation(s, cranfield, d, op).\nplan_before_failure(s, cranfield, []).\n")
    engine.consult_file(str(facts))
    from recall.kb.load import SITUATION_FACTS
    assert task_key(engine, init.facts, 3, SITUATION_FACTS) == base      # a situation's facts: same task
    assert task_key(engine, init.facts, 3) != base                       # unless told they are inert
    assert task_key(engine, init.facts, 4) != base
    engine.consult_text("extra(1).", "<text>")
    assert task_key(engine, init.facts, 3, SITUATION_FACTS) is None      # not all from files: not kept


def test_no_task_is_kept_unless_asked(cache):
    engine = load_engine()
    domain = domain_for(engine)
    domain.task(*problem_of(engine, domain, "cranfield"))
    assert not cache.exists() or not list(cache.glob("*.bin"))


def test_the_plan_command_warm_from_the_kept_task(tmp_path):
    env = dict(os.environ, RECALL_CACHE_DIR=str(tmp_path / "c"))
    runs = [subprocess.run([sys.executable, "-m", "recall", "plan", "--json"], capture_output=True, text=True,
                           timeout=300, env=env) for _ in range(2)]
    assert all(r.returncode == 0 for r in runs)
    cold, warm = (json.loads(r.stdout) for r in runs)
    assert cold["plan"] == warm["plan"] and warm["optimal"] is True and warm["length"] == 53
    assert list((tmp_path / "c" / "tasks").glob("*.bin"))


@pytest.fixture(scope="module")
def skeleton_search(problem):
    domain, s, p = problem
    from recall.kb.episodes.learning import Episode
    from recall.lang import Atom
    # a feature that reads the planning state, beside the kb's state-free ones
    # (feature/2 is multifile: another file may add features)
    domain.engine.consult_text("feature(held_in(O, K), [part_in_pallet(O, K)]).", source="test_features")
    return recovery.SkeletonSearch(p, Episode(Atom("f"), Atom("d"), [], None, [], {}), s.failure, 10)


def _features(domain, s):
    from recall.lang import Struct
    comps = [sol["C"] for sol in domain.engine.solve_text("component_contacts(C, _)")]
    stock = [f for f in s.failure.facts if getattr(f, "name", "") == "part_in_pallet"]
    objs = sorted({f.args[0] for f in stock}, key=str)
    pallets = sorted({f.args[1] for f in stock}, key=str)
    return ([Struct("in_contact_with", (a, b)) for a in comps[:4] for b in comps] +
            [Struct("held_in", (o, q)) for o in objs[:6] for q in pallets])


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=40))
def test_a_feature_holds_as_its_proof_in_the_state_says(problem, skeleton_search, choices):
    """A feature's answer is kept for the states that agree on the fluents its
    proof read (none: every state); the answers on random reachable states
    are those of the proof in each state, for state-free and state-reading
    features alike."""
    domain, s, p = problem
    from recall.kb.episodes.learning import feature_definitions, feature_holds
    search = skeleton_search
    steps = _walk(p.task, p.start, choices)
    states = [next(steps)] + [child for _, _, child in steps]
    feats = _features(domain, s)
    for bits in states[-3:]:
        for f in feats:
            defs = [d for d in feature_definitions(domain.engine) if d[0].name == f.name]
            assert search.holds(f, bits) == feature_holds(domain, defs, p.task.state(bits), f)
    # what each proof read: nothing for the contacts, the pallets' facts for held_in
    masks = {f.name: {m for m, _ in search._features[f]} for f in feats}
    assert masks["in_contact_with"] == {0} and 0 not in masks["held_in"]
