"""The kb path (engine -> tuples) agrees with the file and the test mapping."""
import pytest
from simtest_support import LAYOUT_KB, _read_ground_facts, engine_or_none, nominal_plan, py_expand

engine = engine_or_none()
pytestmark = pytest.mark.skipif(engine is None, reason="lang engine not available yet")


def test_layout_facts_through_engine_match_file():
    from recall.kb.cell_data import layout_facts
    got = sorted(layout_facts(engine), key=repr)
    want = sorted((f for f in _read_ground_facts(LAYOUT_KB) if f[0] != "layout_predicate"), key=repr)
    assert got == want


def test_expansions_match_the_test_mapping():
    from recall.kb.cell_data import expand
    for op in nominal_plan() + ["putdown_object(scara,gp_2,obj_2)", "pickup_object(scara,gp_2,obj_2)",
                                "place_part_in_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)",
                                "disassemble(scara,gp_2,obj_2,cb1,cross_bar,cranfield,fix_1)"]:
        assert expand(engine, op) == py_expand(op), op
