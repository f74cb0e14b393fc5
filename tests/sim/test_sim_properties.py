import math
import re
from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st

from recall.sim.cell import Cell
from recall.sim.kinematics import ScaraKinematics


def test_sim_imports_neither_lang_nor_kb():
    for f in (Path(__file__).resolve().parents[2] / "sim").glob("*.py"):
        text = f.read_text()
        assert not re.search(r"^\s*(from|import)\s+(lang|kb)\b", text, re.M), f.name


@settings(max_examples=25, deadline=None)
@given(r=st.floats(0.12, 0.33), a=st.floats(-2.5, 2.5), th=st.floats(-3.0, 3.0))
def test_held_part_keeps_its_grasp_over_any_reachable_move(layout, r, a, th):
    cell = Cell(layout)
    for op in [("move_above", ("tool_place", "tp_3")), "descend", ("attach_tool", "gp_3"), "ascend",
               ("pallet_in", "pal_2", "pal_sys"), ("move_above", ("pallet_stock", "pal_2", "peg_o3")),
               "descend", ("grip", "peg_o3"), "ascend"]:
        assert cell.execute(op).completed, op
    peg = cell.objects["peg_o3"]
    rel = cell.tip_pose.inverse().compose(peg.pose)
    x, y = r * math.cos(a), r * math.sin(a)
    reading = cell.execute(("move_to", x, y, th))
    if ScaraKinematics(layout.arm).reachable(cell.tip_pose.__class__(x, y, th)):
        assert reading.completed
        assert math.hypot(cell.tip_pose.x - x, cell.tip_pose.y - y) < 1e-9
    now = cell.tip_pose.inverse().compose(peg.pose)
    assert math.hypot(now.x - rel.x, now.y - rel.y) < 1e-6 and reading.presence["gripper_holding"]
