"""The kb path (engine -> tuples) agrees with the file and the test mapping."""
import pytest
from simtest_support import LAYOUT_KB, ROOT, _read_ground_facts, engine_or_none, nominal_plan, py_expand

engine = engine_or_none()
pytestmark = pytest.mark.skipif(engine is None, reason="lang engine not available yet")


def test_layout_facts_through_engine_match_file():
    from recall.kb.cell_data import layout_facts
    got = sorted(layout_facts(engine), key=repr)
    cell = _read_ground_facts(LAYOUT_KB)
    names = {f[1] for f in cell if f[0] == "layout_predicate"}
    # the cell's layout and what the product files add to it
    files = [LAYOUT_KB] + sorted((ROOT / "kb" / "products").glob("*.kb"))
    want = sorted((f for path in files for f in _read_ground_facts(path) if f[0] in names), key=repr)
    assert got == want


def test_expansions_match_the_test_mapping():
    from recall.kb.cell_data import expand
    for op in nominal_plan() + ["putdown_object(scara,gp_2,obj_2)", "pickup_object(scara,gp_2,obj_2)",
                                "place_part_in_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)",
                                "disassemble(scara,gp_2,obj_2,cb1,cross_bar,cranfield,fix_1)"]:
        assert expand(engine, op) == py_expand(op), op


def test_part_colours_are_layout_data_and_reach_the_snapshot():
    from recall.kb.cell_data import layout_facts
    from recall.sim.cell import Cell
    from recall.sim.layout import CellLayout
    layout = CellLayout.from_facts(layout_facts(engine))
    colours = {f[1]: tuple(f[2:]) for f in layout_facts(engine) if f[0] == "part_colour"}
    assert colours and all(layout.parts[p].colour == c for p, c in colours.items())
    snap = Cell(layout).snapshot()
    assert all(tuple(p["colour"]) == colours[p["part"]] for p in snap["parts"] if p["part"] in colours)
