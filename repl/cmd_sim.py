"""`recall sim`: run a plan's task operations on the simulated cell.

The kb expands each task operation into elementary operations; the cell runs
them and reports sensor readings. The run stops after the first task
operation that does not complete. Bad input is found before the run starts:
a plan op that is not a ground term or that no expansion knows (file:line),
a fault naming what the cell does not have or with numbers out of range, an
output path that cannot be written.

With --diagnose the readings are monitored (kb/monitoring.kb and the learned
envelope) and the first failure is diagnosed from them (kb/diagnosis/diagnoser.py);
--plot-ft draws the failed operation's force/torque trace beside the nominal
envelope.
"""
from __future__ import annotations

import argparse
import json
import re
import shlex
import sys
from collections.abc import Iterator
from typing import Any

from recall.sim.faults import FAULT_HELP, FaultSpecError, parse_faults

from . import exitcodes, options
from .output_paths import writable

EPILOG = "fault specs (--fault, repeatable):\n" + FAULT_HELP + """
plan files: a `recall plan --json` file ({"plan": [op, ...]}) or text with one
task operation per line (blank lines and %-comments ignored). Ops are data:
ground terms matched against kb/expansions.kb, never run as goals.

--json keys: ops, sim_seconds, wall_seconds, rtf, final; with --diagnose also
failure ({op, elementary, expectation, deviations, sim_time} or null) and
diagnosis (the ground term as text, or null) with diagnosis_detail.
"""


EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "every operation completed (and, with --diagnose, no failure was seen)"),
    (exitcodes.FAILED, "the run stopped, or --diagnose saw a failure, or (no --plan) the planner found no plan"),
    (exitcodes.USAGE, "bad input, found before the run: a plan op, a fault, an output path, the remote cell"),
    (exitcodes.CELL_LOST, "the remote cell (--cell) was lost during the run"),
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "sim", help="run a plan on the simulated cell",
        description="Run task operations through their kb expansion on the 2D Pymunk cell and "
                    "report elementary operations, sensor readings and the final product.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_problem(p)
    p.add_argument("--plan", metavar="FILE", help="plan file (JSON or one op per line)")
    options.add_kb(p)
    options.add_fault(p)
    options.add_seed(p, 0)
    p.add_argument("--render", metavar="FILE", help="write a PNG of the end state or a GIF of the run")
    p.add_argument("--diagnose", action="store_true",
                   help="monitor the readings and diagnose the first failure from them")
    p.add_argument("--plot-ft", metavar="FILE.png",
                   help="draw the failed operation's force/torque trace beside the nominal envelope")
    options.add_cell(p)
    options.add_json(p)
    p.set_defaults(func=run)


class UsageError(Exception):
    pass


def read_plan(path: str) -> list[str]:
    return [op for op, _ in read_plan_lines(path)]


def read_plan_lines(path: str) -> list[tuple[str, str]]:
    """(op text, "file:line") of every op of a plan file."""
    return list(iter_plan_lines(path))


def iter_plan_lines(path: str) -> Iterator[tuple[str, str]]:
    """(op text, "file:line") of each op of a plan file in turn, so that the
    caller checks each op as it comes and a bad op is reported before the
    rest of the file is looked at. The file is read (and a JSON file decoded)
    here, so that an unreadable file is a UsageError at once; its lines are
    split as they are asked for."""
    from recall.lang import RecallError
    from recall.lang.errors import read_source
    try:
        text = read_source(path, "plan")
    except RecallError as e:
        raise UsageError(str(e)) from None
    first = _SPACE.match(text).end()      # (not text.lstrip(): no copy of a huge file)
    if text[first:first + 1] not in ("{", "["):
        return _text_ops(path, text)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as e:
        raise UsageError(f"{path}:{e.lineno}:{e.colno}: invalid JSON: {e.msg}") from None
    ops = data.get("plan") if isinstance(data, dict) else data
    if not isinstance(ops, list) or not all(isinstance(o, str) for o in ops):
        raise UsageError(f"{path}: expected {{\"plan\": [\"op\", ...]}}")
    return _json_ops(path, text, ops)


def _json_ops(path: str, text: str, ops: list[str]) -> Iterator[tuple[str, str]]:
    pos, line, counted = 0, 1, 0
    for op in ops:
        at = text.find(json.dumps(op), pos)
        if at >= 0:
            line += text.count("\n", counted, at)   # counted from the last op on, not from 0
            counted, pos = at, at + 1
        yield op, f"{path}:{line}"


def _text_ops(path: str, text: str) -> Iterator[tuple[str, str]]:
    for n, line_text in enumerate(_lines(text), 1):
        line_text = line_text.split("%", 1)[0].strip()
        if line_text:
            yield line_text.rstrip("."), f"{path}:{n}"


_SPACE = re.compile(r"\s*")


def _lines(text: str, chunk: int = 1 << 16) -> Iterator[str]:
    """text.splitlines(), a chunk (ending after a newline) at a time."""
    pos = 0
    while pos < len(text):
        end = text.find("\n", pos + chunk)
        end = len(text) if end < 0 else end + 1
        yield from text[pos:end].splitlines()
        pos = end


class NoPlan(Exception):
    """The planner found no plan for the problem: nothing to simulate."""


def planner_plan(problem: str, engine: Any = None) -> list[str]:
    """The planner's plan of `problem`; NoPlan when it has none (an empty
    plan would simulate nothing and call it completed)."""
    from recall.kb.planning import plan_problem
    r = plan_problem(problem, engine=engine)
    if not r.plan:
        raise NoPlan(f"the planner found no plan for {problem} ({r.expanded} nodes expanded): nothing to simulate; "
                     f"`recall plan --problem {shlex.quote(problem)}` says more, or give a plan with --plan")
    return [str(op) for op in r.plan]


def run(args: argparse.Namespace) -> int:
    from recall.lang import RecallError
    from recall.sim.opcua.errors import CellLost

    from .cell_wiring import cell_lost, close_cell
    remote: list[Any] = []          # the remote cell (--cell), closed whatever happens
    try:
        return _run(args, remote)
    except (UsageError, FaultSpecError, RecallError) as e:
        print(f"recall sim: {e}", file=sys.stderr)
        return 2
    except NoPlan as e:
        print(f"recall sim: {e}", file=sys.stderr)
        return exitcodes.FAILED
    except CellLost as e:
        return cell_lost("recall sim", e, store=False)
    finally:
        for cell in remote:
            close_cell(cell)


def _run(args: argparse.Namespace, remote: list[Any]) -> int:
    faults = parse_faults(args.fault)
    if args.render:
        writable(args.render, "--render", (".png", ".gif"))
    if args.plot_ft:
        writable(args.plot_ft, "--plot-ft", (".png",))
    from recall.kb import expand, layout_facts, make_engine, parse_op
    from recall.kb.planning import default_problem
    from recall.sim.cell import Cell, UnknownOperation
    from recall.sim.executor import run_task_ops
    from recall.sim.faults import check_product, validate
    from recall.sim.layout import CellLayout, LayoutError

    try:
        engine = make_engine(extra=args.kb)
    except OSError as e:
        raise UsageError(str(e)) from None
    args.problem = args.problem or default_problem(engine)
    plan = planner_plan(args.problem, engine) if not args.plan else []
    source = iter_plan_lines(args.plan) if args.plan else ((op, f"plan op {i}") for i, op in enumerate(plan, 1))
    try:
        layout = CellLayout.from_facts(layout_facts(engine))
    except LayoutError as e:
        raise UsageError(f"cell layout: {e}") from None
    if args.problem not in layout.products:
        raise UsageError(f"no product {args.problem!r} in the cell layout "
                         f"(known: {', '.join(sorted(layout.products))})")
    monitoring = _Monitoring(args.problem, engine) if args.diagnose or args.plot_ft else None
    # Each op is parsed, expanded and (with --diagnose) checked in the believed
    # state before the next is read: a bad op is reported at once, whatever follows.
    lines, terms, items = [], [], []
    for op, where in source:
        t = parse_op(op, where)
        items.append((op, expand(engine, t, where)))
        if monitoring is not None:
            monitoring.add(t)
        lines.append((op, where))
        terms.append(t)
    objects = {slot.name for pal in layout.pallets.values() for slot in pal.slots}
    objects |= {str(e[2]) for _, ops in items for e in ops if e[0] == "feed" and len(e) > 2}
    validate(faults, layout.tools, layout.feeders, layout.table, objects, set(layout.products[args.problem]))
    check_product(faults, layout, args.problem)
    for f in faults:
        if f.kind in ("collision", "slip") and f.op > len(items):
            raise UsageError(f"fault {f.spec()!r}: the plan has {len(items)} task operations")
    gif = bool(args.render) and args.render.lower().endswith(".gif")
    from .cell_wiring import remote_cell
    remote += [c for c in [remote_cell(args)] if c is not None]
    cell = remote[0] if remote else Cell(layout, faults, seed=args.seed, frame_every=0.25 if gif else None)
    from . import progress
    result = None
    try:
        with progress.bar(f"simulating {args.problem}", len(items), enabled=progress.wanted_for(args)) as cb:
            if monitoring is None:
                report = run_task_ops(cell, items, progress=cb)
            else:
                report, result = monitoring.run(cell, [op for op, _ in lines], progress=cb)
    except UnknownOperation as e:
        raise UsageError(str(e)) from None
    if args.render:
        from recall.sim.render import save_gif, save_png
        if gif:
            save_gif(cell.frames + [cell.snapshot()], args.render)
        else:
            save_png(cell.snapshot(), args.render)
    if args.plot_ft and monitoring is not None:
        monitoring.plot(report, result, args.plot_ft)
    if args.json:
        data = report.to_json()
        if args.diagnose and monitoring is not None:
            event, diagnosis = result if result else (None, None)
            data["failure"] = event.to_json() if event else None
            data["diagnosis"] = diagnosis.text if diagnosis else None
            data["diagnosis_detail"] = diagnosis.to_json() if diagnosis else None
        print(json.dumps(data))
    else:
        _print_table(report, [op for op, _ in lines])
        if args.diagnose:
            _print_diagnosis(result)
        if args.plot_ft:
            print(f"force/torque plot saved to {args.plot_ft}")
    failed = not report.completed or bool(result and result[0] is not None)
    return 1 if failed else 0


class _Monitoring:
    """The believed states along the plan, the monitor and the diagnoser."""

    def __init__(self, problem: str, engine: Any) -> None:
        from recall.kb.diagnosis import Diagnoser, Monitor, knowledge_engine
        from recall.kb.planning import domain_for, problem_of

        self.engine = knowledge_engine(engine)
        domain = domain_for(self.engine)
        state, _ = problem_of(self.engine, domain, problem)
        self.terms: list[Any] = []
        self.domain = domain
        self.states = [state]
        self.steps: list[Any] = []
        self.monitor = Monitor(self.engine)
        self.diagnoser = Diagnoser(self.engine, monitor=self.monitor)

    def add(self, term: Any) -> None:
        """The plan's next op, checked in the state the ops before it leave."""
        from recall.lang import writeq
        check, step = self.domain.check_step(self.states[-1], term)
        if not check.ok or step is None:
            raise UsageError(f"--diagnose needs a valid plan: step {len(self.steps) + 1} {writeq(term)}: "
                             f"{check.message}")
        self.terms.append(term)
        self.steps.append(step)
        self.states.append(self.domain.apply(self.states[-1], step))

    def run(self, cell: Any, labels: list[str], progress: Any = None) -> tuple[Any, tuple[Any, Any]]:
        """The plan on the cell through the supervisor's monitored dispatcher
        (diagnosis.Dispatcher): the run stops at the first failure event, as
        a supervised cell does, and the event is diagnosed. Returns the run's
        report and (event, diagnosis), both None when nothing failed."""
        import time

        from recall.kb.diagnosis import Dispatcher
        from recall.sim.executor import TaskRecord, finish_report

        dispatcher = Dispatcher(self.domain, self.monitor, cell, self.states[0])
        t0, w0 = cell.t, time.perf_counter()
        records: list[Any] = []
        for i, step in enumerate(self.steps):
            if progress is not None:
                progress({"done": i, "item": labels[i], "total": len(self.steps)})
            done = dispatcher.run(step)
            complete = done.event is None and all(r.completed for r in done.readings)
            records.append(TaskRecord(labels[i], done.readings, complete))
            if done.event is not None:
                diagnosis = self.diagnoser.diagnose(done.event, self.terms[i], self.states[i])
                return finish_report(cell, records, t0, w0), (done.event, diagnosis)
        return finish_report(cell, records, t0, w0), (None, None)

    def plot(self, report: Any, result: Any, path: str) -> None:
        from recall.lang import writeq
        from recall.sim.ftplot import save_ft_plot

        event = result[0] if result else None
        if event is not None:
            reading, op = event.reading, event.task_op
            i = self.terms.index(op) if op in self.terms else 0
        else:
            rec = report.ops[-1]
            i = len(report.ops) - 1
            reading = next((r for r in reversed(rec.readings) if r.op[0] in ("press", "descend")), rec.readings[-1])
            op = self.terms[i]
        load = self.monitor.load(op, self.states[i])
        band = self.monitor.envelope.band(op.name, reading.op[0], load)
        from recall.kb.diagnosis import op_text
        title = f"{writeq(op)}: {op_text(tuple(reading.op))}"
        sub = (f"failure: {event.expectation}" if event is not None else "no failure") + \
            (f"; diagnosis {result[1].text}" if result and result[1] is not None else "")
        save_ft_plot(reading.ft, path, title, band, sub)


def _print_diagnosis(result: Any) -> None:
    event, diagnosis = result if result else (None, None)
    if event is None:
        print("monitoring: no failure detected")
        return
    from recall.lang import writeq
    print(f"failure: {writeq(event.task_op)}, elementary {event.to_json()['elementary']}: {event.expectation}")
    for d in event.deviations[1:]:
        print(f"         also {d.text()}")
    print(f"diagnosis: {diagnosis.text} (confidence {diagnosis.confidence:.2f})")
    if diagnosis.unknown:
        print(f"           {diagnosis.message}")
    else:
        print(f"           failure state: delete {[writeq(f) for f in diagnosis.delete]}, "
              f"add {[writeq(f) for f in diagnosis.add]}")
    for d in diagnosis.disagreements:
        print(f"           belief and sensors disagree: {d.text()}")


def _print_table(report: Any, plan: list[str]) -> None:
    from rich.table import Table

    from .progress import stdout_console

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
    c = stdout_console()
    c.print(t)
    c.print(f"sim {report.sim_seconds:.2f} s, wall {report.wall_seconds:.3f} s, "
            f"real-time factor {report.rtf:.0f}x; assembled: {', '.join(report.final['assembled']) or 'nothing'}")
