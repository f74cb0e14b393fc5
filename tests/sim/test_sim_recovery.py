"""The cell executes every valid recovery: the Fig. 5 demonstration after the
Fig. 4 fault, recoveries that put many parts down and pick them up again,
faults during a recovery (slips and collisions on any transfer)."""
import pytest
from simtest_support import items_for, nominal_plan

from recall.kb import KB_DIR
from recall.kb.cell_data import expand, make_engine
from recall.lang import Engine, writeq
from recall.lang.terms import to_list
from recall.sim.cell import Cell
from recall.sim.executor import run_task_ops


@pytest.fixture(scope="module")
def fig4():
    e = Engine()
    e.consult_file(str(KB_DIR / "situations" / "fig4_defective_sp1.kb"))
    plan = [writeq(o) for o in to_list(e.once_text("plan_before_failure(fig4, _, P)")["P"])]
    failed = writeq(e.once_text("failure_situation(fig4, _, _, F)")["F"])
    demo = [writeq(o) for o in to_list(e.once_text("recovery_demonstration(fig4, D)")["D"])]
    return plan, failed, demo


@pytest.fixture(scope="module")
def engine():
    return make_engine()


def run(cell, engine, ops, start):
    return run_task_ops(cell, [(op, expand(engine, op)) for op in ops], start_index=start)


def mates(cell):
    return {c for c, on in cell.mates_occupied().items() if on}


@pytest.mark.parametrize("seed", [0, 5])
def test_fig5_demonstration_runs_after_the_fig4_fault(layout, engine, fig4, seed):
    plan, failed, demo = fig4
    cell = Cell(layout, ["defective:sp1@cb1"], seed=seed)
    rep = run(cell, engine, plan + [failed], 1)
    assert not rep.completed and rep.ops[-1].op == failed
    rec = run(cell, engine, demo, len(plan) + 2)
    assert rec.completed and len(rec.ops) == 24
    assert mates(cell) == {"sp1", "peg1", "peg2", "cb1"}
    # the defective plate lies on the table, a new one is in the fixture
    assert cell.objects["obj_#66"].z == 0.0 and not cell.held
    p = cell.presence()
    assert p["tool"] == "gp_2" and not p["gripper_holding"]


def test_the_nominal_plan_goes_on_after_the_recovery(layout, engine, fig4):
    plan, failed, demo = fig4
    cell = Cell(layout, ["defective:sp1@cb1"], seed=2)
    run(cell, engine, plan + [failed], 1)
    run(cell, engine, demo, len(plan) + 2)
    rest = ["pick_part_from_pallet(scara,gp_2,sft_o1,shaft,pal_1,pal_sys)"]
    rest = ["store_tool(scara,gp_2,tp_2)", "get_tool(scara,gp_3,tp_3)",
            "pick_part_from_pallet(scara,gp_3,peg_o3,spacer_peg,pal_2,pal_sys)",
            "assemble(scara,gp_3,peg_o3,peg3,spacer_peg,cranfield,fix_1)",
            "pick_part_from_pallet(scara,gp_3,peg_o4,spacer_peg,pal_2,pal_sys)",
            "assemble(scara,gp_3,peg_o4,peg4,spacer_peg,cranfield,fix_1)"]
    r = run(cell, engine, rest, len(plan) + 26)
    assert r.completed and mates(cell) == {"sp1", "peg1", "peg2", "peg3", "peg4", "cb1"}


def test_a_recovery_puts_down_six_parts_and_reassembles_them(layout, engine):
    plan = nominal_plan()[:20]          # sp1, the four pegs, p1 and p2 in place, gp_3 on
    cell = Cell(layout, seed=3)
    assert run(cell, engine, plan, 1).completed
    parts = [("p_o2", "p2", "lock_pin"), ("p_o1", "p1", "lock_pin"), ("peg_o4", "peg4", "spacer_peg"),
             ("peg_o3", "peg3", "spacer_peg"), ("peg_o2", "peg2", "spacer_peg"), ("peg_o1", "peg1", "spacer_peg")]
    down = []
    for obj, comp, part in parts:
        down += [f"disassemble(scara,gp_3,{obj},{comp},{part},cranfield,fix_1)", f"putdown_object(scara,gp_3,{obj})"]
    r = run(cell, engine, down, 21)
    assert r.completed and mates(cell) == {"sp1"}
    assert all(cell.objects[o].z == 0.0 for o, _, _ in parts)
    up = []
    for obj, comp, part in reversed(parts):
        up += [f"pickup_part(scara,gp_3,{obj},{part})", f"assemble(scara,gp_3,{obj},{comp},{part},cranfield,fix_1)"]
    r = run(cell, engine, up, 33)
    assert r.completed and mates(cell) == {"sp1", "peg1", "peg2", "peg3", "peg4", "p1", "p2"}


def test_a_slip_during_a_recovery_and_the_part_picked_up_again(layout, engine, fig4):
    plan, failed, demo = fig4
    n = len(plan) + 1
    # the 7th step of the recovery (putdown of peg_o2) slips; the 9th collides
    cell = Cell(layout, ["defective:sp1@cb1", f"slip:op={n + 7},at=0.5"], seed=4)
    run(cell, engine, plan + [failed], 1)
    r = run(cell, engine, demo[:7], n + 1)
    assert not r.completed and not cell.presence()["gripper_holding"]
    o = cell.objects["peg_o2"]
    assert o.z == 0.0 and cell.held is None
    # pick the dropped peg up from where it lies and go on
    r = run(cell, engine, ["pickup_part(scara,gp_3,peg_o2,spacer_peg)", "putdown_object(scara,gp_3,peg_o2)"], n + 8)
    assert r.completed
    r = run(cell, engine, demo[7:], n + 10)
    assert r.completed and mates(cell) == {"sp1", "peg1", "peg2", "cb1"}


def test_a_collision_on_a_later_transfer_then_the_retry(layout, engine):
    plan = nominal_plan()
    cell = Cell(layout, ["collision:op=14,at=0.5"], seed=5)
    r = run(cell, engine, plan[:14], 1)
    assert not r.completed and "protective stop" in r.ops[-1].readings[-1].note
    assert cell.presence()["gripper_holding"]
    # the intruder has withdrawn: the same operation, retried, completes
    r = run(cell, engine, plan[13:], 15)
    assert r.completed and len(mates(cell)) == 17


def test_an_unloaded_transfer_can_collide(layout, engine):
    cell = Cell(layout, ["collision:op=2"], seed=1)
    r = run(cell, engine, nominal_plan()[:2], 1)
    assert not r.completed and r.ops[-1].readings[-1].op[0] == "move_above"
    assert not r.ops[-1].readings[-1].presence["in_position"]


def test_a_part_defective_itself_jams_at_its_entry(layout, engine):
    plan = nominal_plan()[:10]
    cell = Cell(layout, ["defective:peg1@self"], seed=1)
    r = run(cell, engine, plan, 1)
    last = r.ops[-1]
    assert not last.completed and last.readings[-1].op == ("press",)
    travel = last.readings[-2].presence["quill_z"] - last.readings[-1].presence["quill_z"]
    assert 0 < travel < 0.5 * 0.006       # short of where a flawed seat stops it
    # the fault is the component peg1's: the same peg pressed as peg2 goes home
    cell2 = Cell(layout, ["defective:peg1@self"], seed=1)
    items = items_for(plan[:9] + ["assemble(scara,gp_3,peg_o1,peg2,spacer_peg,cranfield,fix_1)"])
    assert run_task_ops(cell2, items).completed
