"""`recall sim`: run a plan's task operations on the simulated cell.

The kb expands each task operation into elementary operations; the cell runs
them and reports sensor readings. The run stops after the first task
operation that does not complete (exit code 1); exit code 2 is a usage error.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from recall.sim.faults import FAULT_HELP, FaultSpecError, parse_faults

EPILOG = "fault specs (--fault, repeatable):\n" + FAULT_HELP + """
plan files: a `recall plan --json` file ({"plan": [op, ...]}) or text with one
task operation per line (blank lines and %-comments ignored).
"""


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sim", help="run a plan on the simulated Cranfield cell",
        description="Run task operations through their kb expansion on the 2D Pymunk cell and "
                    "report elementary operations, sensor readings and the final product.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--problem", default="cranfield", help="problem/product name (default cranfield)")
    p.add_argument("--plan", metavar="FILE", help="plan file (JSON or one op per line)")
    p.add_argument("--fault", metavar="SPEC", action="append", default=[], help="inject a fault (see below)")
    p.add_argument("--seed", type=int, default=0, help="seed for sensor noise and fault timing")
    p.add_argument("--render", metavar="FILE", help="write a PNG of the end state or a GIF of the run")
    p.add_argument("--json", action="store_true", help="print the run report as JSON")
    p.set_defaults(func=run)


class UsageError(Exception):
    pass


def read_plan(path: str) -> list[str]:
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise UsageError(f"cannot read plan {path}: {e.strerror}") from None
    if text.lstrip().startswith("{") or text.lstrip().startswith("["):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as e:
            raise UsageError(f"{path}:{e.lineno}:{e.colno}: invalid JSON: {e.msg}") from None
        ops = data.get("plan") if isinstance(data, dict) else data
        if not isinstance(ops, list) or not all(isinstance(o, str) for o in ops):
            raise UsageError(f"{path}: expected {{\"plan\": [\"op\", ...]}}")
        return ops
    ops = []
    for line in text.splitlines():
        line = line.split("%", 1)[0].strip()
        if line:
            ops.append(line.rstrip("."))
    return ops


def planner_plan(problem: str) -> list[str]:
    try:
        from recall.kb.planner import plan_problem  # type: ignore[import-not-found]
    except ImportError:
        raise UsageError("no --plan given and no planner available") from None
    result = plan_problem(problem)
    if isinstance(result, dict):
        result = result.get("plan", [])
    elif hasattr(result, "plan"):
        result = result.plan
    return [str(op) for op in result]


def run(args: argparse.Namespace) -> int:
    try:
        return _run(args)
    except (UsageError, FaultSpecError) as e:
        print(f"recall sim: {e}", file=sys.stderr)
        return 2


def _run(args: argparse.Namespace) -> int:
    faults = parse_faults(args.fault)
    if args.render and Path(args.render).suffix.lower() not in (".png", ".gif"):
        raise UsageError(f"--render {args.render}: expected a .png or .gif file")
    plan = read_plan(args.plan) if args.plan else planner_plan(args.problem)
    try:
        from recall.kb.cell_data import ExpansionError, expand, layout_facts, make_engine
    except ImportError as e:
        raise UsageError(f"the knowledge engine is not available ({e})") from None
    from recall.sim.cell import Cell, UnknownOperation
    from recall.sim.executor import run_task_ops
    from recall.sim.layout import CellLayout, LayoutError

    engine = make_engine()
    try:
        layout = CellLayout.from_facts(layout_facts(engine))
    except LayoutError as e:
        raise UsageError(f"cell layout: {e}") from None
    if args.problem not in layout.products:
        raise UsageError(f"no product {args.problem!r} in the cell layout "
                         f"(known: {', '.join(sorted(layout.products))})")
    try:
        items = [(op, expand(engine, op)) for op in plan]
    except ExpansionError as e:
        raise UsageError(str(e)) from None
    gif = bool(args.render) and args.render.lower().endswith(".gif")
    cell = Cell(layout, faults, seed=args.seed, frame_every=0.25 if gif else None)
    try:
        report = run_task_ops(cell, items)
    except UnknownOperation as e:
        raise UsageError(str(e)) from None
    if args.render:
        from recall.sim.render import save_gif, save_png
        if gif:
            save_gif(cell.frames + [cell.snapshot()], args.render)
        else:
            save_png(cell.snapshot(), args.render)
    if args.json:
        print(json.dumps(report.to_json()))
    else:
        _print_table(report, plan)
    return 0 if report.completed else 1


def _print_table(report: Any, plan: list[str]) -> None:
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"recall sim: {len(report.ops)}/{len(plan)} task operations")
    t.add_column("#", justify="right")
    t.add_column("task operation")
    t.add_column("elementary")
    t.add_column("ok")
    t.add_column("peak |F| N", justify="right")
    t.add_column("note")
    for i, r in enumerate(report.ops, 1):
        peak = max((abs(s[0]) + abs(s[1]) + abs(s[2]) for s in r.ft), default=0.0)
        notes = "; ".join(x.note for x in r.readings if x.note and not x.note.startswith("holding"))
        t.add_row(str(i), r.op, str(len(r.readings)), "[green]yes" if r.completed else "[red]NO",
                  f"{peak:.1f}", notes)
    c = Console()
    c.print(t)
    c.print(f"sim {report.sim_seconds:.2f} s, wall {report.wall_seconds:.3f} s, "
            f"real-time factor {report.rtf:.0f}x; assembled: {', '.join(report.final['assembled']) or 'nothing'}")
