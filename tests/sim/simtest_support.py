"""Support for the sim tests: the cell layout read from kb/cell_layout.kb.

When the language engine exists the facts come through kb.cell_data (the
product path); before that a tiny reader of ground facts stands in.
"""
from __future__ import annotations

import json
import re
from pathlib import Path

from recall.sim.layout import CellLayout

ROOT = Path(__file__).resolve().parents[2]
LAYOUT_KB = ROOT / "kb" / "cell_layout.kb"

_FACT = re.compile(r"^([a-z][a-z0-9_]*)\((.*)\)\.\s*(?:%.*)?$")
_NUM = re.compile(r"^-?\d+(\.\d+)?([eE]-?\d+)?$")


def _read_ground_facts(path: Path) -> list[tuple]:
    facts = []
    for line in path.read_text().splitlines():
        m = _FACT.match(line.strip())
        if not m:
            continue
        args: list[object] = []
        for a in (x.strip() for x in m.group(2).split(",")):
            if _NUM.match(a):
                args.append(float(a) if any(c in a for c in ".eE") else int(a))
            else:
                args.append(a)
        facts.append((m.group(1), *args))
    return facts


def engine_or_none():
    """The kb engine with the cell files, or None while lang is unavailable."""
    try:
        from recall.kb.cell_data import make_engine
        return make_engine()
    except Exception:   # lang missing or mid-development: fall back, see test_sim_kb_glue
        return None


def layout_facts() -> list[tuple]:
    engine = engine_or_none()
    if engine is None:
        return _read_ground_facts(LAYOUT_KB)
    from recall.kb.cell_data import layout_facts as kb_layout_facts
    return kb_layout_facts(engine)


def load_layout() -> CellLayout:
    return CellLayout.from_facts(layout_facts())


# --- a test-side expansion of task ops (mirrors kb/expansions.kb) ----------

NOMINAL_PLAN = Path(__file__).with_name("nominal_plan.json")
_OP = re.compile(r"^([a-z_]+)\((.*)\)$")


def split_op(text: str) -> tuple[str, list[str]]:
    m = _OP.match(text.strip())
    assert m, text
    return m.group(1), [a.strip().strip("'") for a in m.group(2).split(",")]


def py_expand(text: str) -> list[tuple]:
    name, a = split_op(text)
    table = {
        "set_fixture_for_product": lambda: [("set_fixture", a[0], a[1])],
        "feed_pallet": lambda: [("pallet_in", a[0], a[1])],
        "putaway_pallet": lambda: [("pallet_out", a[0], a[1])],
        "get_tool": lambda: [("ascend",), ("move_above", ("tool_place", a[2])), ("descend",), ("attach_tool", a[1]), ("ascend",)],
        "store_tool": lambda: [("ascend",), ("move_above", ("tool_place", a[2])), ("descend",), ("detach_tool",), ("ascend",)],
        "feed_part": lambda: [("feed", a[0], a[1], a[2])],
        "pick_part_from_feeder": lambda: [("ascend",), ("move_above", ("feeder", a[4])), ("descend",), ("grip", a[2]), ("ascend",)],
        "pick_part_from_pallet": lambda: [("ascend",), ("move_above", ("pallet_stock", a[4], a[2])), ("descend",),
                                          ("grip", a[2]), ("ascend",)],
        "place_part_in_pallet": lambda: [("ascend",), ("move_above", ("pallet_place", a[4], a[2])), ("descend",),
                                         ("release",), ("ascend",)],
        "putdown_object": lambda: [("ascend",), ("move_above", ("table_spot", a[2])), ("descend",), ("release",), ("ascend",)],
        "pickup_object": lambda: [("ascend",), ("move_above", ("object", a[2])), ("descend",), ("grip", a[2]), ("ascend",)],
        "pickup_part": lambda: [("ascend",), ("move_above", ("object", a[2])), ("descend",), ("grip", a[2]), ("ascend",)],
        "assemble": lambda: [("ascend",), ("move_above", ("mate", a[5], a[3])), ("descend",), ("press",), ("release",),
                             ("ascend",)],
        "disassemble": lambda: [("ascend",), ("move_above", ("mate", a[5], a[3])), ("descend",), ("grip", a[2]), ("ascend",)],
    }
    return table[name]()


def nominal_plan() -> list[str]:
    return json.loads(NOMINAL_PLAN.read_text())["plan"]


def items_for(plan: list[str]) -> list[tuple[str, list[tuple]]]:
    return [(op, py_expand(op)) for op in plan]

