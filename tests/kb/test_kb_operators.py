"""Operator semantics: each operator applicable / not applicable in hand-made states."""
import pytest

from recall.kb.planning.planner import Domain
from recall.lang import read_term, writeq

BASE = ["no_tool_attached(scara)", "robot_free(scara)", "tool_in_magazine(gp_1,tp_1)",
        "tool_in_magazine(gp_2,tp_2)", "tool_in_magazine(gp_3,tp_3)", "fixture_available(fix_1)",
        "no_pallet_available(pal_sys)", "pallet_in_system(pal_1,pal_sys)", "pallet_in_system(pal_2,pal_sys)",
        "no_part_available_in_feeder(feeder_sp)", "no_part_available_in_feeder(feeder_cb)",
        "object_type(peg_o1,spacer_peg)", "part_in_pallet(peg_o1,pal_2)"]


def state(domain: Domain, facts, remove=()):
    fs = [f for f in facts if f not in remove]
    return domain.state([read_term(f)[0] for f in fs])


def edit(facts, remove=(), add=()):
    return [f for f in facts if f not in remove] + list(add)


def ok(domain, facts, op):
    check, _ = domain.check_step(state(domain, facts), read_term(op)[0])
    return check


HOLDING_GP1 = edit(BASE, remove=["no_tool_attached(scara)", "tool_in_magazine(gp_1,tp_1)"],
                   add=["current_tool(scara,gp_1)", "toolplace_empty(tp_1)"])
HOLDING_GP3 = edit(BASE, remove=["no_tool_attached(scara)", "tool_in_magazine(gp_3,tp_3)"],
                   add=["current_tool(scara,gp_3)", "toolplace_empty(tp_3)"])
FIXTURE = ["fixture_with_product(fix_1,cranfield)"]
SP1_DONE = ["assembled(sp1,cranfield,fix_1)", "represented_by(sp1,obj_1)", "object_type(obj_1,side_plate)"]

CASES = [
    # (facts, op, applicable)
    (BASE, "set_fixture_for_product(fix_1,cranfield)", True),
    (BASE + ["fixture_breakdown(fix_1)"], "set_fixture_for_product(fix_1,cranfield)", False),
    (BASE, "feed_pallet(pal_2,pal_sys)", True),
    (BASE + ["pallet_system_breakdown(pal_sys)"], "feed_pallet(pal_2,pal_sys)", False),
    (edit(BASE, ["no_pallet_available(pal_sys)"], ["pallet_available(pal_2,pal_sys)"]), "feed_pallet(pal_1,pal_sys)", False),
    (edit(BASE, ["no_pallet_available(pal_sys)"], ["pallet_available(pal_2,pal_sys)"]), "putaway_pallet(pal_2,pal_sys)", True),
    (BASE, "putaway_pallet(pal_2,pal_sys)", False),
    (BASE, "get_tool(scara,gp_1,tp_1)", True),
    (BASE, "get_tool(scara,gp_1,tp_2)", False),
    (BASE + ["robot_arm_breakdown(scara)"], "get_tool(scara,gp_1,tp_1)", False),
    (BASE + ["tool_breakdown(gp_1)"], "get_tool(scara,gp_1,tp_1)", False),
    (HOLDING_GP1, "get_tool(scara,gp_2,tp_2)", False),
    (HOLDING_GP1, "store_tool(scara,gp_1,tp_1)", True),
    (HOLDING_GP1, "store_tool(scara,gp_1,tp_2)", False),
    (edit(HOLDING_GP1, ["robot_free(scara)"], ["object_in_robot(obj_1,scara)"]), "store_tool(scara,gp_1,tp_1)", False),
    (HOLDING_GP1 + ["tool_breakdown(gp_1)"], "store_tool(scara,gp_1,tp_1)", True),
    (BASE, "feed_part(feeder_sp,obj_1,side_plate)", True),
    (BASE, "feed_part(feeder_sp,peg_o1,side_plate)", False),          # not a new object
    (BASE, "feed_part(feeder_cb,obj_1,side_plate)", False),
    (BASE + ["feeder_jammed(feeder_sp)"], "feed_part(feeder_sp,obj_1,side_plate)", False),
    (BASE + ["feeder_stock_empty(feeder_sp)"], "feed_part(feeder_sp,obj_1,side_plate)", False),
    (edit(HOLDING_GP1, ["no_part_available_in_feeder(feeder_sp)"],
          ["object_type(obj_1,side_plate)", "part_available_in_feeder(obj_1,feeder_sp)"]),
     "pick_part_from_feeder(scara,gp_1,obj_1,side_plate,feeder_sp)", True),
    (edit(HOLDING_GP1, ["no_part_available_in_feeder(feeder_sp)"],
          ["object_type(obj_1,side_plate)", "part_available_in_feeder(obj_1,feeder_sp)", "defective(obj_1)"]),
     "pick_part_from_feeder(scara,gp_1,obj_1,side_plate,feeder_sp)", False),
    (edit(HOLDING_GP3, ["no_part_available_in_feeder(feeder_sp)"],
          ["object_type(obj_1,side_plate)", "part_available_in_feeder(obj_1,feeder_sp)"]),
     "pick_part_from_feeder(scara,gp_3,obj_1,side_plate,feeder_sp)", False),   # wrong tool
    (edit(HOLDING_GP3, ["no_pallet_available(pal_sys)"], ["pallet_available(pal_2,pal_sys)"]),
     "pick_part_from_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)", True),
    (HOLDING_GP3, "pick_part_from_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)", False),  # pallet not in
    (edit(HOLDING_GP3, ["no_pallet_available(pal_sys)"], ["pallet_available(pal_2,pal_sys)", "robot_arm_breakdown(scara)"]),
     "pick_part_from_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)", False),
    (edit(HOLDING_GP3, ["no_pallet_available(pal_sys)", "robot_free(scara)", "part_in_pallet(peg_o1,pal_2)"],
          ["pallet_available(pal_2,pal_sys)", "object_in_robot(peg_o1,scara)"]),
     "place_part_in_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)", True),
    (edit(HOLDING_GP3, ["no_pallet_available(pal_sys)", "robot_free(scara)", "part_in_pallet(peg_o1,pal_2)"],
          ["pallet_available(pal_2,pal_sys)", "object_in_robot(peg_o1,scara)", "defective(peg_o1)"]),
     "place_part_in_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)", False),
    (edit(HOLDING_GP3, ["robot_free(scara)", "part_in_pallet(peg_o1,pal_2)"], ["object_in_robot(peg_o1,scara)"]),
     "putdown_object(scara,gp_3,peg_o1)", True),
    (edit(HOLDING_GP3, ["part_in_pallet(peg_o1,pal_2)"], ["object_on_table(peg_o1)"]),
     "pickup_object(scara,gp_3,peg_o1)", True),
    (edit(HOLDING_GP3, ["part_in_pallet(peg_o1,pal_2)"], ["object_on_table(peg_o1)"]),
     "pickup_part(scara,gp_3,peg_o1,spacer_peg)", True),
    (edit(HOLDING_GP1, ["part_in_pallet(peg_o1,pal_2)"], ["object_on_table(peg_o1)"]),
     "pickup_part(scara,gp_1,peg_o1,spacer_peg)", False),
    (edit(HOLDING_GP3, ["part_in_pallet(peg_o1,pal_2)"], ["object_on_table(peg_o1)", "tool_breakdown(gp_3)"]),
     "pickup_part(scara,gp_3,peg_o1,spacer_peg)", False),
]

HOLD_PEG = edit(HOLDING_GP3, ["robot_free(scara)", "part_in_pallet(peg_o1,pal_2)", "fixture_available(fix_1)"],
                ["object_in_robot(peg_o1,scara)"] + FIXTURE + SP1_DONE)
CASES += [
    (HOLD_PEG, "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", True),
    (HOLD_PEG + ["defective(peg_o1)"], "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", False),
    (HOLD_PEG + ["defective(obj_1)"], "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", False),  # Fig. 4
    (HOLD_PEG + ["robot_arm_breakdown(scara)"], "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", False),
    (edit(HOLD_PEG, SP1_DONE), "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", False),  # precedence
    (HOLD_PEG, "assemble(scara,gp_3,peg_o1,cb1,spacer_peg,cranfield,fix_1)", False),   # wrong part type
    (HOLD_PEG + ["assembled(peg1,cranfield,fix_1)"], "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)", False),
    (edit(HOLDING_GP1, ["fixture_available(fix_1)"], FIXTURE + SP1_DONE),
     "disassemble(scara,gp_1,obj_1,sp1,side_plate,cranfield,fix_1)", True),
    (edit(HOLDING_GP1, ["fixture_available(fix_1)"], FIXTURE + SP1_DONE + ["assembled(peg1,cranfield,fix_1)"]),
     "disassemble(scara,gp_1,obj_1,sp1,side_plate,cranfield,fix_1)", False),   # a successor is assembled
]


@pytest.mark.parametrize("facts,op,expected", CASES, ids=[f"{c[1]}-{c[2]}-{i}" for i, c in enumerate(CASES)])
def test_operator_applicability(domain, facts, op, expected):
    check = ok(domain, facts, op)
    assert check.ok is expected, check.message
    # the compiled search agrees with the step check
    applicable = {s.text() for s in domain.applicable(state(domain, facts))}
    if expected and "obj_1" not in op or expected and op.startswith(("pick", "assemble", "disassemble")):
        assert op in applicable
    if not expected:
        assert op not in applicable


def test_effects_of_assemble(domain):
    s = state(domain, HOLD_PEG)
    _, step = domain.check_step(s, read_term("assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)")[0])
    after = {writeq(f) for f in domain.apply(s, step)}
    assert {"assembled(peg1,cranfield,fix_1)", "represented_by(peg1,peg_o1)", "robot_free(scara)"} <= after
    assert "object_in_robot(peg_o1,scara)" not in after
    assert "current_tool(scara,gp_3)" in after     # Keep is kept


def test_unmet_condition_is_reported(domain):
    check = ok(domain, HOLD_PEG + ["defective(obj_1)"], "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,cranfield,fix_1)")
    assert check.section == "Keep"
    assert "defective" in writeq(check.condition)
    check = ok(domain, BASE, "get_tool(scara,gp_1,tp_2)")
    assert check.section == "Del" and writeq(check.condition) == "tool_in_magazine(gp_1,tp_2)"


def test_fresh_names_in_search(domain):
    steps = domain.applicable(state(domain, BASE))
    assert "feed_part(feeder_sp,obj_1,side_plate)" in {s.text() for s in steps}
    s2 = state(domain, BASE + ["object_type(obj_4,side_plate)", "object_on_table(obj_4)"])
    assert "feed_part(feeder_sp,obj_5,side_plate)" in {s.text() for s in domain.applicable(s2)}
