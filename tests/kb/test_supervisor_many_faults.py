"""Several faults on one product (issue 27): after a recovery has replaced a
part, the replaced part stays in the belief, unusable, and a later failure's
recovery neither replaces its type again nor wants it back; the belief equals
the sensors after every recovery; and "no recovery exists" is exit 5's
no_recovery wherever it is found (the planner as expert too)."""
from __future__ import annotations

import pytest
from supervisor_support import wiring

from recall.kb.episodes.situations import GoalVocabulary, RecoveryGoal
from recall.kb.episodes.store import EpisodeStore
from recall.kb.planning.planner import domain_for
from recall.kb.state import State
from recall.kb.supervision.demonstrators import PlannerDemonstrator
from recall.kb.supervision.supervisor import Supervisor
from recall.lang import read_term, writeq
from recall.repl.cell_wiring import score_truth
from recall.repl.cmd_supervise import exit_code


def parse_term(text: str):
    return read_term(text)[0]


def supervise(tmp_path, problem: str, faults: list[str], store: bool = True):
    w = wiring()
    c = w.cell(w.faults(faults, problem, None), 1)

    def go(s):
        sup = Supervisor(c, engine=w.engine, store=s, demonstrator=PlannerDemonstrator(), problem=problem)
        r = sup.run()
        score_truth(c, r)
        return r
    if not store:
        return go(None)
    with EpisodeStore(tmp_path / "episodes.sqlite") as s:
        return go(s)


@pytest.mark.parametrize("problem, faults, classes", [
    # the reproduction of issue 27: the shaft replaced from the pallet, then the gripper breaks
    ("cranfield", ["defective:sft1@lv1", "toolbreak:gp_3"], ["defective_assembly", "tool_failure"]),
    # a defective part and a jammed feeder, on the gear-box
    ("gearbox", ["defective:sh1@gr1", "jam:feeder_hs"], ["feeder_jam", "defective_assembly"]),
    # two defects, on the gear-box
    ("gearbox", ["defective:gr1@gr2", "defective:cv1@sc1"], ["defective_assembly", "defective_assembly"]),
    # two defects, on the Cranfield product
    ("cranfield", ["defective:sft1@lv1", "defective:sp1@cb1"], ["defective_assembly", "defective_assembly"]),
])
def test_two_faults_are_both_recovered(tmp_path, problem, faults, classes):
    r = supervise(tmp_path, problem, faults)
    assert r.completed and r.stopped is None and not r.no_recovery, r.stopped
    assert [f.diagnosis_class for f in r.failures] == classes
    assert all(f.recovered_by != "none" for f in r.failures)
    # the belief is the sensors' after every recovery, and at the end
    assert all(f.belief_matches_sensors for f in r.failures)
    assert r.belief_matches_sensors
    assert exit_code(r) == 0


@pytest.mark.parametrize("store", [True, False])
def test_a_part_truly_missing_is_no_recovery_whoever_proves_it(tmp_path, store):
    """Both gear shafts defective and the third spent on the first: no sound
    shaft is left and no feeder supplies one. With no store the planner as
    expert proves it; with one the episode learned from the first failure
    matches and its search proves it: exit 5 either way, and the message
    says so."""
    r = supervise(tmp_path, "gearbox", ["defective:sh1@gr1", "defective:sh2@gr2"], store)
    assert not r.completed and r.no_recovery
    last = r.failures[-1]
    assert last.recovered_by == "none" and last.message.startswith("no recovery exists: ")
    assert "gear_shaft" in last.message
    assert exit_code(r) == 5


def test_replaced_types_leave_out_a_part_the_expected_state_has_unusable():
    """A failure state that still holds the shaft a recovery replaced
    (defective, on the table) replaces no shaft when the expected state has
    it defective too; a newly defective one is replaced."""
    domain = domain_for(wiring().engine)
    vocab = GoalVocabulary.of(domain.engine)
    f = [parse_term(t) for t in ("object_type(sft_o1,shaft)", "object_type(sft_o2,shaft)",
                                 "object_type(peg_o1,spacer_peg)", "defective(sft_o1)")]
    failure = State(f)
    assert RecoveryGoal.replaced_types(failure, vocab) == {parse_term("shaft")}
    assert RecoveryGoal.replaced_types(failure, vocab, State(f)) == set()
    newly = State(f + [parse_term("defective(peg_o1)")])
    assert RecoveryGoal.replaced_types(newly, vocab, State(f)) == {parse_term("spacer_peg")}


@pytest.mark.parametrize("comp", ["sft1", "p1"])
def test_a_part_replaced_during_the_recovery_of_another_failure(tmp_path, comp):
    """A collision at the assembly of `comp`, then, in its recovery, the
    assembly again and `comp`'s part is found defective: the nested recovery
    takes a spare from the stock, and the collision's recovery is done with
    the spare in place (its goal no longer wants the spare back in the
    pallet)."""
    w = wiring()
    sup = Supervisor(w.cell([], 1), engine=w.engine, problem="cranfield")
    ops = [writeq(op) for op in sup.nominal_plan()]
    at = next(i for i, op in enumerate(ops, 1) if op.startswith("assemble(") and f",{comp}," in op)
    r = supervise(tmp_path, "cranfield", [f"collision:op={at},at=0.5", f"defective:{comp}@self"])
    assert [(f.depth, f.diagnosis_class) for f in r.failures] == [(0, "unknown_object"), (1, "defective_part")]
    assert r.completed and r.stopped is None, r.stopped
    assert all(f.belief_matches_sensors for f in r.failures) and r.belief_matches_sensors
