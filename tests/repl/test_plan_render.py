"""`recall plan --render`: the plan as a timeline of the cell's resources."""
from __future__ import annotations

import json

from PIL import Image

from recall.kb.load import load_engine
from recall.kb.planning.planner import astar, domain_for, problem_of
from recall.repl.cli import main
from recall.repl.plan_render import timeline


def cranfield_timeline():
    engine = load_engine()
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    r = astar(domain, init, goal)
    return r, timeline(engine, domain, init, r.steps, "t")


def test_every_operation_has_its_place_in_the_rows_of_the_resources_it_names():
    r, tl = cranfield_timeline()
    assert [row.name for row in tl.rows] == ["gp_1", "gp_2", "gp_3", "pal_1", "pal_2", "fix_1",
                                             "feeder_cb", "feeder_sp"]
    placed = {i for row in tl.rows for i, _, _ in row.marks}
    assert placed == set(range(1, r.length + 1))
    fixture = next(row for row in tl.rows if row.name == "fix_1")
    assembled = [text for _, cls, text in fixture.marks if cls == "assemble"]
    assert len(assembled) == 17 and set(assembled) >= {"sp1", "cb1", "sp2", "p6"}
    assert tl.classes[:5] == ["assemble", "disassemble", "pick", "place", "nil"]


def test_a_grippers_bar_runs_from_its_get_tool_to_its_store_tool():
    r, tl = cranfield_timeline()
    ops = [s.text() for s in r.steps]
    for row in tl.rows:
        if row.kind != "gripper":
            continue
        gets = [i for i, op in enumerate(ops, 1) if op.startswith(f"get_tool(scara,{row.name},")]
        stores = [i for i, op in enumerate(ops, 1) if op.startswith(f"store_tool(scara,{row.name},")]
        assert row.spans == list(zip(gets, stores))


def test_recall_plan_render_writes_the_picture(tmp_path, capsys):
    out = tmp_path / "plan.png"
    assert main(["plan", "--render", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["render"] == str(out) and data["length"] == 53
    w, h = Image.open(out).size
    assert w > 1000 and h > 300


def test_a_render_path_that_cannot_be_written_is_exit_2(tmp_path, capsys):
    assert main(["plan", "--render", str(tmp_path / "plan.txt")]) == 2
    assert "expected a .png file" in capsys.readouterr().err
    assert main(["plan", "--render", "/nonexistent-dir/plan.png"]) == 2
    assert "no such directory" in capsys.readouterr().err


def test_a_tool_change_is_labelled_in_its_grippers_row():
    """The get/store-tool boxes said nothing (issue 27): `get` and `store`."""
    r, tl = cranfield_timeline()
    ops = [s.text() for s in r.steps]
    for row in tl.rows:
        if row.kind != "gripper":
            continue
        for i, _, text in row.marks:
            if ops[i - 1].startswith("get_tool("):
                assert text == "get"
            elif ops[i - 1].startswith("store_tool("):
                assert text == "store"
    assert any(text == "get" for row in tl.rows for _, _, text in row.marks)
