"""Several faults found at once: the retrieved skeleton composed over them
(kb/episodes/composition.py, co_diagnosis/3 in diagnoses.kb)."""
from pathlib import Path

import pytest

from recall.kb.episodes import recovery
from recall.kb.episodes.clustering import Cluster, Step
from recall.kb.episodes.composition import co_diagnoses, compose, orders
from recall.kb.episodes.recovery import instantiate
from recall.kb.episodes.service import recover_situation, situation_from_file
from recall.kb.episodes.situations import RecoveryGoal
from recall.lang import writeq
from recall.lang.terms import Struct, mklist, variables_of

SITUATIONS = Path(__file__).parents[2] / "kb" / "situations"
DEEP = Path(__file__).parents[1] / "data" / "plate_and_shaft_defective.kb"
# the lever's assembly fails on a defective side plate, and the inspection
# finds the shaft defective too (a deep defect: the shaft stands on the plate)
SECOND_FAULT = "failure_observation(shaft_lever, [], [defective(sft_o1)]).\n"


@pytest.fixture(scope="module")
def two_faults(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "two_faults.kb"
    path.write_text((SITUATIONS / "shaft_lever.kb").read_text() + "\n" + SECOND_FAULT)
    return path


def loaded(path):
    return situation_from_file(str(path))


def valid(domain, situation, result) -> bool:
    run = domain.replay(situation.failure, [s.op for s in result.steps])
    return result.solved and run.ok and RecoveryGoal.of(domain, situation).reached(run.state)


def test_the_other_fault_is_found_from_the_kb(two_faults):
    _, domain, s = loaded(two_faults)
    found = co_diagnoses(domain.engine, s.failure, s.failed_op, s.diagnosis)
    assert [writeq(d) for d in found] == ["defective_assembly(sft_o1,sft1,cranfield,fix_1)"]


def test_a_single_fault_has_no_other(two_faults):
    _, domain, s = loaded(SITUATIONS / "shaft_lever.kb")
    assert co_diagnoses(domain.engine, s.failure, s.failed_op, s.diagnosis) == []


def test_the_composed_skeleton_keeps_the_failed_operation_once(two_faults, training_store):
    _, domain, s = loaded(two_faults)
    (_, stored), = recovery.candidate_episodes(domain, training_store, s.failed_op, s.diagnosis, None)[:1]
    other, = co_diagnoses(domain.engine, s.failure, s.failed_op, s.diagnosis)
    first = instantiate(domain.engine, stored, s.failed_op, s.diagnosis)
    second = instantiate(domain.engine, stored, s.failed_op, other)
    composed = compose([first, second])
    texts = [writeq(i.op) for i in composed.skeleton if isinstance(i, Step)]
    # the steps about the lever (put it down, pick it, assemble it) once each
    assert texts.count("place(lv_o1)") == 1 and texts.count("assemble(lv_o1,lv1)") == 1
    assert texts[0] == "place(lv_o1)" and texts[-1] == "assemble(lv_o1,lv1)"
    # each fault's own steps, the second's all-bound ones optional
    assert "disassemble('obj_#1',sp1)" in texts and "disassemble(sft_o1,sft1)" in texts
    steps = {writeq(i.op): i for i in composed.skeleton if isinstance(i, Step)}
    assert steps["disassemble(sft_o1,sft1)"].optional and not steps["disassemble('obj_#1',sp1)"].optional
    # the copies do not share a variable
    middle = len(first.skeleton) - 3
    one, two = composed.skeleton[1:1 + middle], composed.skeleton[1 + middle:1 + 2 * middle]
    def vars_of(items):
        return {id(v) for i in items for v in variables_of(Struct("i", (mklist(i.ops if isinstance(i, Cluster)
                                                                              else [i.op]), mklist(i.features))))}
    assert vars_of(one) and vars_of(two) and not vars_of(one) & vars_of(two)
    assert len(orders([first, second])) == 2 and orders([first]) == [[first]]


def test_with_no_heuristic_the_composed_skeleton_recovers(training_store):
    """The skeleton alone does not lead there (its lookup runs out, and so do
    the guided and the blind search); composed over both faults it does, by
    lookup."""
    engine, domain, s = loaded(DEEP)
    r, _ = recover_situation(engine, domain, s, training_store, heuristic="blind", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup" and valid(domain, s, r)


def test_without_the_composition_the_blind_search_runs_out(training_store, monkeypatch):
    monkeypatch.setattr(recovery, "co_diagnoses", lambda *a: [])
    engine, domain, s = loaded(DEEP)
    r, _ = recover_situation(engine, domain, s, training_store, heuristic="blind", order="paper")
    assert not r.solved


def test_two_faults_and_a_plan_either_way(two_faults, training_store):
    engine, domain, s = loaded(two_faults)
    r, _ = recover_situation(engine, domain, s, training_store, heuristic="blind", order="paper", budget=5000)
    assert r.solved_by == "skeleton" and valid(domain, s, r)


@pytest.mark.parametrize("path", [DEEP, "two_faults"])
def test_with_the_kb_estimate_several_faults_go_to_the_complete_search(path, two_faults, training_store):
    """More faults than the skeleton is about, and the kb's estimate: the
    complete search plans at once, the shortest recovery (a skeleton's plan,
    one fault after the other, need not be), and says the episodes matched."""
    path = two_faults if path == "two_faults" else path
    engine, domain, s = loaded(path)
    r, _ = recover_situation(engine, domain, s, training_store)
    engine, domain, s = loaded(path)
    u, _ = recover_situation(engine, domain, s, training_store, guided=False)
    assert valid(domain, s, r) and r.length == u.length and r.expanded == u.expanded
    assert r.solved_by == "fallback" and r.matched == 1 and r.tried == []


def test_a_step_past_the_expected_state_ranks_last(training_store):
    """The lookup ranks a binding that assembles what the expected state
    does not hold (a component assembled before its time) as it ranks one
    that undoes what it holds: on this reordered plan the composed skeleton
    is then a lookup, not a search."""
    from recall.kb.episodes.lookup import SkeletonLookup
    engine, domain, s = loaded(Path(__file__).parents[1] / "data" / "plate_and_shaft_reordered.kb")
    r, _ = recover_situation(engine, domain, s, training_store, heuristic="blind", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup" and valid(domain, s, r)
    problem = recovery.RecoveryProblem(domain, s.failure, s.expected, RecoveryGoal.of(domain, s).types)
    (_, stored), = recovery.candidate_episodes(domain, training_store, s.failed_op, s.diagnosis, None)[:1]
    bound = instantiate(domain.engine, stored, s.failed_op, s.diagnosis)
    walker = recovery.SkeletonSearch(problem, bound, s.failure, 100)
    beyond = {writeq(f) for i, f in enumerate(problem.task.facts) if SkeletonLookup(walker, 10).beyond >> i & 1}
    assert "assembled(sp2,cranfield,fix_1)" in beyond
    assert not any(writeq(f) in beyond for f in s.expected.facts)


def test_a_pick_whose_only_assembly_goes_past_the_expected_state_waits(training_store):
    """The look-ahead judges a pick by the assemblies it allows: a lock pin
    whose only free seat now is one the expected state leaves empty is not
    picked yet (its own seat comes once the pegs are back): the skeleton
    alone is then a lookup, where it ran out before."""
    engine, domain, s = loaded(Path(__file__).parents[1] / "data" / "plate_defective_pin_first.kb")
    r, _ = recover_situation(engine, domain, s, training_store, heuristic="blind", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup" and valid(domain, s, r)


THREE = Path(__file__).parents[1] / "data" / "two_pegs_and_plate_defective.kb"


@pytest.fixture(scope="module")
def campaign_store(tmp_path_factory):
    """The store a campaign learned (k3, seed 3), copied: its defective_assembly episode."""
    import shutil

    from recall.kb.episodes.store import EpisodeStore
    path = tmp_path_factory.mktemp("campaign") / "episodes.sqlite"
    shutil.copy(Path(__file__).parents[1] / "data" / "episodes_campaign_k3_seed3.sqlite", path)
    with EpisodeStore(path) as store:
        yield store


def test_the_kb_puts_the_fault_under_the_others_first():
    """co_diagnosis_first/2: the side plate, which both pegs stand on, before
    them; the two pegs, neither under the other, in the order given."""
    from recall.kb.episodes.composition import first_order
    _, domain, s = loaded(THREE)
    others = co_diagnoses(domain.engine, s.failure, s.failed_op, s.diagnosis)
    faults = [s.diagnosis, *others]
    components = [writeq(d.args[1]) for d in faults]
    assert components[0] == "peg2" and sorted(components[1:]) == ["peg1", "sp1"]
    order = [components[i] for i in first_order(domain.engine, s.failure, faults)]
    assert order == ["sp1", *(c for c in components if c != "sp1")]


def test_the_kb_order_is_tried_after_the_diagnosed_fault_first():
    a, b, c = object(), object(), object()
    assert orders([a, b, c], [2, 0, 1]) == [[a, b, c], [c, a, b]]
    assert orders([a, b, c], [0, 1, 2]) == [[a, b, c], [c, b, a]]     # the same: the reverse
    assert orders([a, b], [1, 0]) == orders([a, b]) == [[a, b], [b, a]]


def test_three_faults_the_base_first_are_a_lookup(campaign_store):
    """Two pegs and the side plate under them defective: neither the
    diagnosed fault first nor the reverse leads there (the plate's steps
    take the pegs off and put them back, after or between the pegs' own);
    the kb's order, the plate first, is a lookup."""
    engine, domain, s = loaded(THREE)
    r, _ = recover_situation(engine, domain, s, campaign_store, heuristic="blind", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup" and valid(domain, s, r)


def test_without_the_kb_order_three_faults_run_out(campaign_store, monkeypatch):
    monkeypatch.setattr(recovery, "first_order", lambda engine, failure, faults: list(range(len(faults))))
    engine, domain, s = loaded(THREE)
    r, _ = recover_situation(engine, domain, s, campaign_store, heuristic="blind", order="paper")
    assert not r.solved


PEG_AND_SHAFT = Path(__file__).parents[1] / "data" / "peg_and_shaft_defective.kb"


def test_of_the_composed_orders_lookups_the_cheapest_plan_is_kept(campaign_store, monkeypatch):
    """A peg and the shaft defective: both composed orders are lookups, and
    the first found (the diagnosed fault first) takes the shaft off and puts
    parts back twice; the other order's is the recovery kept."""
    engine, domain, s = loaded(PEG_AND_SHAFT)
    r, _ = recover_situation(engine, domain, s, campaign_store, heuristic="blind", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup" and valid(domain, s, r)
    monkeypatch.setattr(recovery, "_cheapest_lookup", lambda problem, found, walkers: (found, 0))
    first, _ = recover_situation(engine, domain, s, campaign_store, heuristic="blind", order="paper")
    assert first.reuse == "lookup" and valid(domain, s, first)
    assert len(r.steps) < len(first.steps)
