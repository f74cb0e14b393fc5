"""Reuse as a lookup: a fitting skeleton instantiated without a search."""
from pathlib import Path

import pytest

from recall.kb.episodes import recovery
from recall.kb.episodes.clustering import Step
from recall.kb.episodes.learning import Episode
from recall.kb.episodes.lookup import SkeletonLookup, lookup_budget
from recall.kb.episodes.service import recover_situation, situation_from_file
from recall.kb.episodes.situations import RecoveryGoal, goal_of
from recall.lang import writeq
from recall.lang.terms import Atom, Struct, Var

SITUATIONS = Path(__file__).parents[2] / "kb" / "situations"
SHIPPED = sorted(p.stem for p in SITUATIONS.glob("*.kb"))


@pytest.fixture(scope="module")
def store(training_store):
    return training_store


def recover(store, name, **kw):
    engine, domain, situation = situation_from_file(str(SITUATIONS / f"{name}.kb"))
    result, _ = recover_situation(engine, domain, situation, store, **kw)
    return domain, situation, result


def valid(domain, situation, result) -> bool:
    run = domain.replay(situation.failure, [s.op for s in result.steps])
    return result.solved and run.ok and RecoveryGoal.of(domain, situation).reached(run.state)


def test_the_training_case_is_a_lookup(store):
    domain, s, r = recover(store, "fig4_defective_sp1", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup"
    assert valid(domain, s, r) and r.length == 24
    assert r.to_json()["reuse"] == "lookup"


@pytest.mark.parametrize("heuristic", ["kb", "blind"])
def test_the_lookup_needs_no_heuristic(store, heuristic):
    """The same plan whichever estimate the searches would use: the lookup evaluates none."""
    plans = {h: recover(store, "four_pegs", heuristic=h, order="paper")[2] for h in ("kb", heuristic)}
    assert all(r.reuse == "lookup" for r in plans.values())
    assert plans["kb"].plan == plans[heuristic].plan


def test_without_the_lookup_the_guided_search_plans(store):
    domain, s, r = recover(store, "fig4_defective_sp1", lookup=False, order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "search" and valid(domain, s, r)


def test_a_lookup_beats_the_blind_search(store):
    """Where the skeleton fits, the lookup visits a few states per step; the
    complete search without an estimate does not find the plan within 20
    times as many nodes."""
    domain, s, looked = recover(store, "fig4_defective_sp1", heuristic="blind", order="paper")
    _, _, blind = recover(store, "fig4_defective_sp1", heuristic="blind", guided=False, budget=5000)
    assert looked.reuse == "lookup" and looked.expanded < blind.expanded / 20
    assert not blind.solved and blind.expanded >= 5000


@pytest.mark.parametrize("name", SHIPPED)
def test_every_plan_is_valid_and_no_longer_than_the_search(store, name):
    domain, s, r = recover(store, name)
    _, _, unguided = recover(store, name, guided=False)
    if unguided.unsolvable:
        assert r.unsolvable
        return
    assert valid(domain, s, r)
    assert r.length <= unguided.length
    assert not r.optimal or r.cost <= unguided.cost


def test_a_skeleton_that_does_not_fit_gives_up_and_the_search_plans(store):
    """A skeleton whose step no operation of this failure matches (it names
    a component the product does not have): the lookup returns no plan, and
    the recovery is still planned, by the complete search."""
    engine, domain, s = situation_from_file(str(SITUATIONS / "shaft_lever.kb"))
    alien = Episode(s.failed_op, s.diagnosis, [Step(Struct("disassemble", (Var(), Atom("no_such_component"))))])
    problem = recovery.RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))
    walker = recovery.SkeletonSearch(problem, alien, s.failure, 100)
    path, visited = SkeletonLookup(walker, lookup_budget(1)).run()
    assert path is None and 0 < visited <= lookup_budget(1)
    r = recovery.plan_recovery(domain, s.failure, s.failed_op, s.diagnosis, s.expected, episode=alien,
                               replaced_types=goal_of(s, domain))
    assert r.solved and r.solved_by == "fallback" and r.reuse is None and valid(domain, s, r)


def test_the_budget_grows_with_the_skeleton():
    assert lookup_budget(24) > lookup_budget(4) > 0


def test_action_elimination_drops_a_detour_and_keeps_the_plan_valid(store):
    """An operation the plan does not need, put in front of a recovery, is
    taken out; every kept operation still applies in turn and the goal holds."""
    from recall.kb.episodes.lookup import eliminate_actions
    engine, domain, s = situation_from_file(str(SITUATIONS / "fewer_pegs.kb"))
    problem = recovery.RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))
    r = recovery.plan_recovery(domain, s.failure, s.failed_op, s.diagnosis, s.expected, guided=False,
                               replaced_types=goal_of(s, domain))
    path = [problem.task.ops.index(next(o for o in problem.task.ops if o.op == st.op)) for st in r.steps]

    def run(ks):
        bits = problem.start
        for k in ks:
            assert problem.task.ops[k].applicable(bits)
            bits = problem.task.apply(bits, k)
        return bits

    detours = [k for k, _ in problem.task.successors(problem.start) if problem.task.ops[k].operator.name
               == "feed_part"]
    assert detours, "a feeder operation applies at the failure"
    longer = detours[:1] + path
    shorter = eliminate_actions(problem.task, problem.start, longer, problem.reached)
    assert len(shorter) <= len(path) and problem.reached(run(shorter))


DATA = Path(__file__).parents[1] / "data"


def _walker(path, store):
    """The lookup of the retrieved skeleton alone over the situation at `path`."""
    engine, domain, s = situation_from_file(str(path))
    problem = recovery.RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain), "blind")
    (_, stored), = recovery.candidate_episodes(domain, store, s.failed_op, s.diagnosis, None)[:1]
    bound = recovery.instantiate(engine, stored, s.failed_op, s.diagnosis)
    walker = recovery.SkeletonSearch(problem, bound, s.failure, 100, order="paper")
    return problem, walker, SkeletonLookup(walker, 100)


def _fact(problem, text):
    return next(problem.task.fact_bit(f) for f in problem.task.facts if writeq(f) == text)


def test_a_rest_no_operation_can_take_is_dead(store):
    """A step bound so that no operation of the task has its shape (a peg
    assembled as the cross bar) can never be taken: the rest is dead."""
    problem, walker, lookup = _walker(DATA / "peg_and_pin_defective.kb", store)
    wrong = Struct("assemble", (Atom("peg_o2"), Atom("cb1")))
    last = recovery._Entry("step", Struct("assemble", (Var(), Atom("cb1"))))
    assert not lookup.dead(problem.start, (last,), {})
    assert lookup.dead(problem.start, (recovery._Entry("step", wrong), last), {})
    # an optional step may be skipped
    assert not lookup.dead(problem.start, (recovery._Entry("step", wrong, optional=True), last), {})


def test_a_fact_past_the_expected_state_that_nothing_left_deletes_is_dead(store):
    """A component on that the expected state does not hold, and no step
    left to take it off (the logistics never do): the rest is dead; with a
    disassembly left, it is not."""
    problem, walker, lookup = _walker(DATA / "peg_and_pin_defective.kb", store)
    past = lookup.beyond & -lookup.beyond          # one fact past the expected state
    assert past and not problem.start & past
    last = recovery._Entry("step", Struct("assemble", (Var(), Atom("cb1"))))
    assert not lookup.dead(problem.start, (last,), {})
    assert lookup.dead(problem.start | past, (last,), {})
    off = recovery._Entry("step", Struct("disassemble", (Var(), Var())))
    assert not lookup.dead(problem.start | past, (off, last), {})


def test_a_step_whose_slot_is_taken_for_good_is_dead(store):
    """The failed operation's assembly left for the end, its slot filled by
    another object and nothing left to take it off: the rest is dead."""
    problem, walker, lookup = _walker(DATA / "peg_and_pin_defective.kb", store)
    last = walker.start[:1] + walker.start[-2:]     # put the cross bar down, pick it, assemble it
    assert [e.kind for e in last] == ["step"] * 3 and not lookup.dead(problem.start, last, {})
    filled = _fact(problem, "assembled(cb1,cranfield,fix_1)")
    assert lookup.dead(problem.start | filled, last, {})


def test_the_lookup_does_not_follow_a_dead_rest(store):
    """Two faults, the defective peg and a lock pin assembled before it: the
    skeleton composed over both is a lookup, which it is not when the lookup
    follows rests that cannot reach the goal (it runs out, and so does the
    guided search)."""
    engine, domain, s = situation_from_file(str(DATA / "peg_and_pin_defective.kb"))
    r, _ = recover_situation(engine, domain, s, store, heuristic="blind", order="paper")
    assert r.solved_by == "skeleton" and r.reuse == "lookup" and valid(domain, s, r)


def test_without_the_dead_rests_the_lookup_runs_out(store, monkeypatch):
    def required_only(self, bits, rest, subst):
        reach = self._rest_reach(rest, subst)
        return reach is not None and bool(self.problem.required & ~bits & ~reach[0])
    monkeypatch.setattr(SkeletonLookup, "dead", required_only)
    engine, domain, s = situation_from_file(str(DATA / "peg_and_pin_defective.kb"))
    r, _ = recover_situation(engine, domain, s, store, heuristic="blind", order="paper")
    assert r.reuse != "lookup"
