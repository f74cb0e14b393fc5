"""Operations and beliefs as Golog frames (kb/operation_frames.kb): the
supervisor dispatches through send/3 on op_K frames, keeps the believed
state in frame slots, and demons -- the shipped one and a user's -- fire."""
from __future__ import annotations

import io
import json
import subprocess
import sys

import pytest
from supervisor_support import cell, wiring

from recall.kb.diagnosis.dispatch import Dispatcher
from recall.kb.diagnosis.monitoring import Monitor
from recall.kb.episodes.store import EpisodeStore
from recall.kb.load import load_engine
from recall.kb.supervision.demonstrators import PlannerDemonstrator
from recall.kb.supervision.operation_frames import OperationFrames
from recall.kb.supervision.supervisor import Supervisor
from recall.lang import PrologError, writeq
from recall.lang.frames import frame_store


def _value(engine, frame, slot):
    vals = frame_store(engine).local_values(frame, slot)
    return [writeq(v.term) for v in vals]


@pytest.fixture
def faulty_run(tmp_path):
    """One supervised product with a defective side plate, the planner as
    expert (each test its own: the frames are the engine's, and the engine
    is shared)."""
    store = EpisodeStore(tmp_path / "e.sqlite")
    sup = Supervisor(cell(["defective:sp1@cb1"]), engine=wiring().engine, store=store,
                     demonstrator=PlannerDemonstrator())
    result = sup.run()
    yield sup, result
    store.close()


def test_the_dispatcher_expands_every_operation_through_send(monkeypatch, tmp_path):
    """With the old path (Dispatcher.expansion) broken, the product still runs:
    every expansion came from send(op_K, get_op_expansion, E)."""
    sent = []
    real = OperationFrames.expansion
    monkeypatch.setattr(OperationFrames, "expansion", lambda self, name: sent.append(name) or real(self, name))
    monkeypatch.setattr(Dispatcher, "expansion", lambda self, op: pytest.fail("expanded without the frame"))
    sup = Supervisor(cell([]), engine=wiring().engine)
    result = sup.run()
    assert result.completed and len(sent) == result.ops_executed == 53
    assert sent[:3] == ["op_1", "op_2", "op_3"]
    assert all(_value(sup.engine, f"op_{k}", "status") == ["done"] for k in range(1, 54))


def test_a_failed_operation_is_recovered_and_its_recovery_are_frames(faulty_run):
    sup, result = faulty_run
    assert result.completed and len(result.failures) == 1
    failed = f"op_{[k for k in range(1, 200) if _value(sup.engine, f'op_{k}', 'failure')][0]}"
    assert _value(sup.engine, failed, "status") == ["recovered"]
    assert _value(sup.engine, failed, "recovery") == ["planner"]
    assert _value(sup.engine, failed, "failure")[0].startswith("'defective_assembly(")
    store = frame_store(sup.engine)
    recoveries = [n for n in store.frames if n.startswith("recovery_op_")]
    assert recoveries and all(_value(sup.engine, n, "recovery_of") == [failed] for n in recoveries)
    assert all(_value(sup.engine, n, "status") == ["done"] for n in recoveries)


def test_the_shipped_demon_gives_the_monitor_the_load(monkeypatch):
    """operation_started (an if_changed demon of tasklevel_operator) keeps
    the load of a running operation; the monitor is not asked for it."""
    monkeypatch.setattr(Monitor, "load", lambda *a: pytest.fail("the load did not come from the frame"))
    sup = Supervisor(cell([]), engine=wiring().engine)
    assert sup.run().completed
    loads = {writeq(frame_store(sup.engine).local_values(f"op_{k}", "operation")[0].term).split("(")[0]:
             _value(sup.engine, f"op_{k}", "load")[0] for k in range(1, 54)}
    assert loads["get_tool"] == "none" and loads["pick_part_from_pallet"] != "none"


def test_the_believed_state_is_frame_slots_in_step(faulty_run):
    sup, _ = faulty_run
    e = sup.engine
    facts = set(sup.dispatch.state.facts)
    from recall.kb.supervision.belief_frames import slot_of
    for f in facts:
        s = slot_of(f)
        if s is not None:
            assert writeq(s[2]) in _value(e, s[0], s[1]), writeq(f)
    assert _value(e, "scara", "robot_free") == ["true"]            # a device frame gains the slot
    assert "[cranfield,fix_1]" in _value(e, "sp1", "assembled")     # a component's frame too
    assert _value(e, "p_o1", "instance_of") == ["believed_object"]  # an object no frame names becomes one
    assert _value(e, "p_o1", "object_type") == ["lock_pin"]
    # nothing is left of a fact no longer believed
    held = [f for f in facts if writeq(f).startswith("object_in_robot(")]
    assert not held and _value(e, "obj_1", "object_in_robot") == []


def test_operation_frames_are_not_operators():
    """An op_K frame is an instance of an operator: loading the operators
    again (a domain made after a plan) does not take it for one."""
    from recall.kb.operators import load_operators
    e = load_engine()
    n = len(load_operators(e))
    OperationFrames(e, lambda k: "get_tool").plan([_term("get_tool(scara,gp_1,tp_1)")])
    assert len(load_operators(e)) == n


def _term(text):
    from recall.lang import read_term
    return read_term(text)[0]


def test_send_to_a_frame_without_the_method_is_an_existence_error():
    e = load_engine()
    OperationFrames(e, lambda k: "get_tool").plan([_term("get_tool(scara,gp_1,tp_1)")])
    with pytest.raises(PrologError, match="op_1/no_such_method"):
        list(e.solve_text("send(op_1, no_such_method, E)"))
    sol = next(iter(e.solve_text("send(op_1, get_op_expansion, E)")))
    assert writeq(sol["E"]) == "[ascend,move_above(tool_place(tp_1)),descend,attach_tool(gp_1),ascend]"


def test_a_renamed_operation_is_expanded_as_dispatched():
    """The supervisor may rename a plan's new object after the frames were
    made (feed_part(F, obj_2, P) run as obj_3): the frame follows the
    operation dispatched, and so does its expansion."""
    e = load_engine()
    frames = OperationFrames(e, lambda k: "feed_part")
    frames.plan([_term("feed_part(feeder_sp,obj_2,side_plate)")])
    frames.bind("op_1", _term("feed_part(feeder_sp,obj_3,side_plate)"))
    assert _value(e, "op_1", "operation") == ["feed_part(feeder_sp,obj_3,side_plate)"]
    assert [writeq(x) for x in frames.expansion("op_1")] == ["feed(feeder_sp,obj_3,side_plate)"]


def test_plan_in_the_top_level_makes_the_operation_frames():
    from recall.repl.kb_predicates import install
    e = load_engine()
    e.out = io.StringIO()
    install(e)
    assert e.once_text("plan(cranfield)") is not None
    e.out = io.StringIO()
    assert e.once_text("show_frame(op_12)") is not None
    shown = e.out.getvalue()
    assert "instance_of: assemble_component" in shown and "status: planned" in shown and "index: 12" in shown


USER_DEMONS = """
:- new_demon(believed_object, defective, if_added, log_defective).
log_defective(F, defective, _) :- format(user_error, "demon: ~w became defective~n", [F]).
:- new_demon(tasklevel_operator, status, if_changed, broken_demon).
broken_demon(_, _, _, _) :- X is foo + 1, X > 0.
"""


def test_a_user_demon_fires_under_recall_supervise_and_a_throwing_one_is_reported(tmp_path):
    kb = tmp_path / "demons.kb"
    kb.write_text(USER_DEMONS)
    out = subprocess.run([sys.executable, "-m", "recall", "supervise", "--kb", str(kb), "--fault", "defective:sp1@cb1",
                          "--operator", "planner", "--store", str(tmp_path / "s.sqlite"), "--json"],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "demon: obj_" in out.stderr and "became defective" in out.stderr
    assert "warning: demon broken_demon (if_changed of slot status, frame op_1)" in out.stderr
    assert "Traceback" not in out.stderr
    report = json.loads(out.stdout)
    assert report["completed"] and report["demon_errors"]
    assert all("broken_demon" in m for m in report["demon_errors"])
    with EpisodeStore(tmp_path / "s.sqlite") as store:      # nothing lost: the recovery was learned
        assert len(list(store.all())) == 1
