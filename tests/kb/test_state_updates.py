"""The diagnoses' state updates learned from the sensors at the failures
(kb/diagnosis/state_updates.py), beside the hand-written ones."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
from diagnosis_support import cell_campaign

from recall.kb.diagnosis.monitoring import Monitor
from recall.kb.diagnosis.state_updates import ClassUpdate, learn_update, learn_updates, lift
from recall.lang import read_term


def _t(text):
    return read_term(text)[0]


@pytest.fixture(scope="module")
def campaign_updates():
    campaign = cell_campaign()
    monitor = Monitor(campaign.engine)
    examples = campaign.examples(18, 5, "heldout", monitor)
    return {u.label: u for u in learn_updates(monitor, examples)}


def test_a_lost_part_is_learned_from_the_gripper_sensor(campaign_updates):
    """The gripper reads empty while the belief holds the part: the belief
    loses object_in_robot and the robot is free; the table is not sensed, so
    object_on_table is the hand-written list's alone."""
    u = campaign_updates["part_lost"]
    assert u.failures >= 1 and u.consistent and u.unexplained == 0
    assert u.learned[0] == (("object_in_robot(Op3,Op1)",), ("robot_free(Op1)",))
    assert u.handwritten[0] == (("object_in_robot(Op3,Op1)",), ("object_on_table(Op3)", "robot_free(Op1)"))
    assert u.confirms and not u.agrees


def test_what_no_presence_sensor_sees_is_not_learned(campaign_updates):
    """A defect or a jam changes no presence sensor: nothing is learned, and
    the hand-written update (a fluent the sensors cannot see) is kept."""
    met = [campaign_updates[k] for k in ("defective_part", "defective_assembly", "feeder_jam", "tool_failure")
           if k in campaign_updates]
    assert len(met) >= 2
    for u in met:
        assert u.learned and set(u.learned) == {((), ())}
        assert u.handwritten[0][1] and not u.agrees and u.confirms


def test_lifting_names_the_failed_operation_s_arguments():
    op = _t("pickup_object(scara,gp_1,p_o3)")
    assert lift([_t("object_in_robot(p_o3,scara)"), _t("defective(other)")], op) == \
        ("defective(_)", "object_in_robot(Op3,Op1)")


def test_a_state_the_sensors_agree_with_needs_no_update():
    campaign = cell_campaign()
    monitor = Monitor(campaign.engine)
    state = campaign.init
    presence = campaign.make_cell([], 1).presence()
    assert learn_update(monitor, state, _t("get_tool(scara,gp_1,tp_1)"), presence) == ([], [], True)


def test_the_update_of_a_class_agrees_only_when_learned_the_same_everywhere():
    u = ClassUpdate("x", 2, [(("a",), ()), (("a",), ())], [(("a",), ()), (("a",), ())])
    assert u.consistent and u.agrees
    u.learned[1] = (("b",), ())
    assert not u.consistent and not u.agrees and not u.confirms


def test_recall_diagnose_eval_reports_the_updates():
    out = subprocess.run([sys.executable, "-m", "recall", "diagnose", "eval", "--examples", "9", "--json"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    updates = json.loads(out.stdout)["state_updates"]
    assert updates and all({"class", "failures", "learned", "handwritten", "agrees", "confirms"} <= set(u)
                           for u in updates)
