import math

import pytest
from simtest_support import items_for, nominal_plan

from recall.sim.cell import Cell, UnknownOperation
from recall.sim.executor import run_task_ops
from recall.sim.protocol import CellProtocol

G = 9.81


def run(layout, faults=(), seed=0, plan=None):
    cell = Cell(layout, faults, seed=seed)
    return cell, run_task_ops(cell, items_for(plan or nominal_plan()))


@pytest.fixture(scope="module")
def nominal(layout):
    return run(layout)


def op_index(report, text_start):
    return next(i for i, r in enumerate(report.ops) if r.op.startswith(text_start))


def peak(trace, ch):
    return max(abs(s[ch]) for s in trace)


def test_cell_implements_protocol(layout):
    assert isinstance(Cell(layout), CellProtocol)


def test_nominal_plan_assembles_all_components(nominal):
    cell, rep = nominal
    assert len(rep.ops) == 53 and rep.completed
    assert sorted(rep.final["assembled"]) == sorted(cell.layout.products["cranfield"])
    assert rep.final["tool"] is None and rep.final["gripper_holding"] is False
    assert rep.sim_seconds > 30


def test_grasped_part_follows_gripper(layout):
    cell = Cell(layout)
    for op in [("move_above", ("tool_place", "tp_1")), "descend", ("attach_tool", "gp_1"), "ascend",
               ("feed", "feeder_sp", "obj_1", "side_plate"), ("move_above", ("feeder", "feeder_sp")),
               "descend", ("grip", "obj_1"), "ascend"]:
        assert cell.execute(op).completed, op
    part = cell.objects["obj_1"]
    rel = cell.tip_pose.inverse().compose(part.pose)
    for target in [(0.1, 0.25, 0.5), (-0.15, -0.2, -1.0), (0.25, 0.05, 2.0)]:
        r = cell.execute(("move_to", *target))
        assert r.completed and r.presence["gripper_holding"]
        now = cell.tip_pose.inverse().compose(part.pose)
        assert math.hypot(now.x - rel.x, now.y - rel.y) < 1e-6
        assert math.hypot(part.pose.x - target[0], part.pose.y - target[1]) < 1e-3 + math.hypot(rel.x, rel.y)
        # the wrist sensor carries the payload's weight
        fz = sum(s[2] for s in r.ft) / len(r.ft)
        assert fz == pytest.approx(-part.part.mass * G, abs=0.1)


def test_unreachable_move_is_refused(layout):
    cell = Cell(layout)
    before = cell.tip_pose
    r = cell.execute(("move_to", 0.0, -0.4, 0.0))
    assert not r.completed and "unreachable" in r.note
    assert cell.tip_pose == before


def test_insertion_succeeds_on_free_mate(nominal):
    cell, rep = nominal
    i = op_index(rep, "assemble(scara,gp_1,obj_1,sp1")
    press = next(r for r in rep.ops[i].readings if r.op == ("press",))
    assert press.completed and press.presence["mates"]["sp1"]
    # pressed home: the seat pushes back with the confirmation force
    assert 8 < press.ft[-1][2] < 20


def test_insertion_obstructed_on_defective_base(layout, nominal):
    _, nom = nominal
    cell, rep = run(layout, ["defective:sp1@cb1"])
    last = rep.ops[-1]
    assert last.op.startswith("assemble(scara,gp_2,obj_2,cb1") and not last.completed
    assert last.readings[-1].op == ("press",)
    s = last.readings[-1].presence
    assert s["mates"]["peg1"] and s["mates"]["peg2"] and not s["mates"]["cb1"]
    assert s["gripper_holding"]
    nom_press = nom.ops[op_index(nom, "assemble(scara,gp_2,obj_2,cb1")].ft
    assert peak(last.ft, 2) > 25 > peak(nom_press, 2)
    # the flaw is off-centre: the reaction shows as a moment
    assert max(peak(last.ft, 3), peak(last.ft, 4)) > 10 * max(peak(nom_press, 3), peak(nom_press, 4))


def test_defective_everywhere_blocks_the_first_peg(layout):
    _, rep = run(layout, ["defective:sp1"])
    assert rep.ops[-1].op.startswith("assemble(scara,gp_3,peg_o1,peg1") and not rep.ops[-1].completed


def diverges(nom, rep):
    """First task op whose completion or final sensors differ from nominal."""
    for a, b in zip(nom.ops, rep.ops):
        if a.completed != b.completed or a.to_json()["sensors"] != b.to_json()["sensors"]:
            return b
    return None


@pytest.mark.parametrize("fault, op_start, check", [
    ("obstacle:0.0,0.24", "assemble(scara,gp_1,obj_1,sp1",
     lambda r: math.hypot(*max(((s[0], s[1]) for s in r.ft), key=lambda v: math.hypot(*v))) > 25),
    ("obstacle:-0.22,-0.03,h=0.02", "pick_part_from_feeder(scara,gp_2",
     lambda r: peak(r.ft, 2) > 25),
    ("collision:op=10", "assemble(scara,gp_3,peg_o1,peg1",
     lambda r: max(math.hypot(s[0], s[1]) for s in r.ft) > 25),
    ("slip:op=12", "assemble(scara,gp_3,peg_o2,peg2",
     lambda r: not r.readings[-1].presence["gripper_holding"] and abs(r.ft[-1][2]) < 0.15),
    ("toolbreak:gp_2", "pick_part_from_feeder(scara,gp_2",
     lambda r: r.readings[-1].op[0] == "grip" and not r.readings[-1].presence["gripper_holding"]),
    ("jam:feeder_cb", "feed_part(feeder_cb",
     lambda r: r.readings[-1].presence["feeders"]["feeder_cb"] == {"slot": False, "chute": True}),
    ("empty:feeder_sp", "feed_part(feeder_sp",
     lambda r: r.readings[-1].presence["feeders"]["feeder_sp"] == {"slot": False, "chute": False}),
])
def test_each_fault_has_a_sensor_signature(layout, nominal, fault, op_start, check):
    _, nom = nominal
    _, rep = run(layout, [fault])
    d = diverges(nom, rep)
    assert d is not None and not d.completed and d.op.startswith(op_start), (d and d.op)
    assert d is rep.ops[-1]
    assert check(d)
    # the nominal run, at the same operation, shows none of it
    n = nom.ops[len(rep.ops) - 1]
    assert n.completed and not check(n)


def test_slipped_part_lies_on_the_table(layout):
    cell, rep = run(layout, ["slip:op=12"])
    o = cell.objects["peg_o2"]
    assert o is not cell.held and o.z == 0.0
    assert not cell.mates_occupied()["peg2"]


def test_same_seed_same_run(layout):
    plan = nominal_plan()[:12]
    a = run(layout, ["slip:op=12"], seed=7, plan=plan)[1].to_json()
    b = run(layout, ["slip:op=12"], seed=7, plan=plan)[1].to_json()
    c = run(layout, ["slip:op=12"], seed=8, plan=plan)[1].to_json()
    for rep in (a, b, c):
        rep.pop("wall_seconds"), rep.pop("rtf")
    assert a == b
    assert a != c and [o["completed"] for o in a["ops"]] == [o["completed"] for o in c["ops"]]


def test_unknown_elementary_op_is_an_error(layout):
    with pytest.raises(UnknownOperation, match="unknown elementary operation 'fly"):
        Cell(layout).execute(("fly", "away"))


def test_press_without_a_part_does_not_complete(layout):
    r = Cell(layout).execute("press")
    assert not r.completed


def test_recovery_style_operations_after_a_failed_insertion(layout):
    """After the Fig. 4 failure the cell accepts putdown, disassemble, pickup,
    pallet placement: the operations a recovery plan is made of."""
    cell, rep = run(layout, ["defective:sp1@cb1"])
    assert not rep.completed
    rec = ["putdown_object(scara,gp_2,obj_2)", "store_tool(scara,gp_2,tp_2)", "get_tool(scara,gp_3,tp_3)",
           "disassemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", "putdown_object(scara,gp_3,peg_o1)",
           "pickup_object(scara,gp_3,peg_o1)", "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)",
           "feed_pallet(pal_2,pal_sys)", "disassemble(scara,gp_3,p_o2,p2,lock_pin,cranfield,fix_1)",
           "place_part_in_pallet(scara,gp_3,p_o2,lock_pin,pal_2,pal_sys)"]
    r2 = run_task_ops(cell, items_for(rec), start_index=len(rep.ops) + 1)
    assert [r.completed for r in r2.ops] == [True] * len(rec)
    s = cell.presence()
    assert not s["mates"]["p2"] and s["mates"]["peg1"] and not s["gripper_holding"]
    assert s["pallet_slots"]["p_o2"]
    # the cross bar lies on a table spot, off the product
    bar = cell.objects["obj_2"].pose
    assert any(abs(bar.x - x) < 1e-6 and abs(bar.y - y) < 1e-6 for x, y in layout.table_spots.values())


def test_disassembly_is_blocked_by_a_part_on_top(layout):
    cell, rep = run(layout, plan=nominal_plan()[:41])   # sp2 is on
    assert rep.completed
    r = run_task_ops(cell, items_for(["store_tool(scara,gp_1,tp_1)", "get_tool(scara,gp_3,tp_3)",
                                      "disassemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)"]),
                     start_index=42)
    last = r.ops[-1]
    assert not last.completed and last.readings[-1].op[0] in ("descend", "grip")
    assert not last.readings[-1].presence["gripper_holding"] and last.readings[-1].presence["mates"]["peg1"]


def test_obstacle_on_pallet_stock_blocks_the_pick(layout):
    # a foreign box sitting on peg_o1 in pal_2 once the pallet comes in
    ppose = layout.pallet_systems["pal_sys"].compose(
        next(s for s in layout.pallets["pal_2"].slots if s.name == "peg_o1").rel)
    cell, rep = run(layout, [f"obstacle:{ppose.x},{ppose.y},h=0.08"], plan=nominal_plan()[:9])
    last = rep.ops[-1]
    assert last.op.startswith("pick_part_from_pallet(scara,gp_3,peg_o1") and not last.completed
    assert last.readings[-1].op == ("descend",) and peak(last.ft, 2) > 25
    assert not last.readings[-1].presence["gripper_holding"]


def test_the_run_reports_each_task_operation_as_it_starts(layout):
    items = items_for(nominal_plan()[:6])
    seen = []
    report = run_task_ops(Cell(layout, (), seed=0), items, progress=seen.append)
    assert [i["done"] for i in seen] == list(range(6)) and {i["total"] for i in seen} == {6}
    assert [i["item"] for i in seen] == [r.op for r in report.ops]
    seen.clear()
    run_task_ops(Cell(layout, (), seed=0), iter(items[:2]), progress=seen.append)
    assert [i["done"] for i in seen] == [0, 1] and all("total" not in i for i in seen)   # a stream: no total
