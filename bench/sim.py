"""Benchmark: real-time factor of the full nominal Cranfield run, headless.

Reads the layout and the nominal plan the same way the tests do when the kb
engine is not usable, so the figure measures the simulator alone:
    python bench/sim.py [--repeat N] [--plan FILE]
Target (DESIGN.md §7): >= 50x real time.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from recall.sim.cell import Cell  # noqa: E402
from recall.sim.executor import run_task_ops  # noqa: E402
from recall.sim.layout import CellLayout  # noqa: E402

DEFAULT_PLAN = ROOT / "tests" / "sim" / "nominal_plan.json"


def load(plan_path: Path) -> tuple[CellLayout, list[tuple[str, list[tuple]]], str]:
    """Layout + expanded plan: via the kb engine if it works, else the test reader."""
    plan = json.loads(plan_path.read_text())["plan"]
    try:
        from recall.kb.cell_data import expand, layout_facts, make_engine
        e = make_engine()
        return CellLayout.from_facts(layout_facts(e)), [(op, expand(e, op)) for op in plan], "kb engine"
    except Exception:
        sys.path.insert(0, str(ROOT / "tests" / "sim"))
        from simtest_support import LAYOUT_KB, _read_ground_facts, py_expand
        return (CellLayout.from_facts(_read_ground_facts(LAYOUT_KB)), [(op, py_expand(op)) for op in plan],
                "test reader")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--plan", type=Path, default=DEFAULT_PLAN)
    args = ap.parse_args()
    layout, items, source = load(args.plan)
    rtfs, sps = [], []
    for i in range(args.repeat):
        cell = Cell(layout, seed=i)
        w0 = time.perf_counter()
        rep = run_task_ops(cell, items)
        wall = time.perf_counter() - w0
        if not rep.completed:
            print(f"nominal run did not complete: {rep.ops[-1].op}", file=sys.stderr)
            return 1
        rtfs.append(rep.sim_seconds / wall)
        sps.append(cell.steps / wall)
    print(f"nominal Cranfield run: {len(items)} task ops, {rep.sim_seconds:.1f} s simulated, "
          f"{cell.steps} steps of {1000 * (rep.sim_seconds / cell.steps):.1f} ms  (layout/expansion: {source})")
    print(f"wall per run: median {rep.sim_seconds / statistics.median(rtfs):.3f} s over {args.repeat} runs")
    print(f"real-time factor: median {statistics.median(rtfs):.0f}x  (min {min(rtfs):.0f}x, target >= 50x)")
    print(f"steps per second: median {statistics.median(sps):.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
