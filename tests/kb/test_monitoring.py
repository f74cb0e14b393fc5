"""Execution monitoring: expectations and the learned envelope on the cell."""
import random

import pytest
from diagnosis_support import cell_campaign, fig4_plan

from recall.kb.diagnosis.monitoring import Deviation, Monitor, MonitorError, check_trace
from recall.kb.state import State
from recall.lang import read_term


@pytest.fixture(scope="module")
def campaign():
    return cell_campaign()


@pytest.fixture(scope="module")
def monitor(campaign):
    return Monitor(campaign.engine)


@pytest.mark.parametrize("seed", [11, 12])
def test_no_false_alarm_on_nominal_runs(campaign, monitor, seed):
    plan = campaign.plan(random.Random(seed), 0.3)
    ev, i = campaign.run(plan, [], 500 + seed, monitor)
    assert ev is None and i == len(plan.ops)


def test_no_false_alarm_on_another_order(campaign, monitor):
    plan, *_ = fig4_plan(campaign)
    ev, _ = campaign.run(plan, [], 3, monitor)
    assert ev is None


@pytest.mark.parametrize("spec, elementary, sensor", [
    ("defective:sp1@cb1", "press", "in_position"),
    ("slip:op=5,at=0.5", "move_above", "gripper_holding"),
    ("collision:op=2,at=0.5", "move_above", "in_position"),
    ("toolbreak:gp_3", "grip", "gripper_holding"),
    ("jam:feeder_cb", "feed", "feeder_slot(feeder_cb)"),
    ("empty:feeder_sp", "feed", "feeder_slot(feeder_sp)"),
    ("obstacle:-0.22,-0.03,h=0.02", "descend", "in_position"),
    ("defective:obj_#76@self", "press", "in_position"),
])
def test_every_fault_kind_is_detected(campaign, monitor, spec, elementary, sensor):
    plan, *_ = fig4_plan(campaign)
    ev, i = campaign.run(plan, [spec], 4, monitor)
    assert ev is not None and ev.elementary[0] == elementary
    assert ev.deviations[0].sensor == sensor
    assert any(d.sensor == "controller" for d in ev.deviations)   # the controller stopped too


def test_a_trace_of_the_wrong_shape_is_an_error():
    with pytest.raises(MonitorError, match="wrong shape"):
        check_trace([(0.0,) * 6] * 14)
    with pytest.raises(MonitorError, match="15 samples of 6 numbers"):
        check_trace([("a",) * 6] * 15)


def test_belief_against_sensors(campaign, monitor):
    plan, *_ = fig4_plan(campaign)
    ev, _ = campaign.run(plan, [], 5, monitor)
    cell = campaign.make_cell([], 5)
    presence = cell.presence()
    assert monitor.check_belief(plan.states[0], presence) == []
    held, _ = read_term("object_in_robot(obj_1, scara)")
    wrong = State(set(plan.states[0].facts) | {held})
    devs = monitor.check_belief(wrong, presence)
    assert Deviation("gripper_holding", "true", "false") in devs
