"""`recall demo`: the whole story of the paper in one run.

1. Plan the Cranfield assembly (A*, 53 operations, optimal).
2. Run the plan on the simulated cell, then again with the Fig. 4 fault
   (a flaw at the cross bar's seat on sp1): the insertion of cb1 stops short,
   and the sensors show it.
3. Learn the recovery episode from the operator's Fig. 5 demonstration and
   print its skeleton (Fig. 7).
4. Recover, guided by that one episode, from other failures that share its
   key (kb/situations/), each plan checked step by step.

The episode store is a temporary file unless --store is given.
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from recall.kb import KB_DIR

TRAINING = KB_DIR / "situations" / "fig4_defective_sp1.kb"
EXAMPLES = KB_DIR / "situations"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="plan, simulate, learn from a demonstration, recover",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--store", metavar="PATH", help="episode store to use (default: a temporary one)")
    p.add_argument("--render", metavar="FILE.png", help="save a picture of the cell at the failure")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from rich.console import Console

    console = Console()
    err = Console(stderr=True)
    try:
        return _demo(args, console)
    except Exception as exc:       # a demo must explain, not dump a traceback
        from recall.lang import RecallError
        if isinstance(exc, (RecallError, OSError, ValueError)):
            err.print(f"recall demo: {exc}")
            return 2
        raise


def _demo(args: argparse.Namespace, console) -> int:
    from recall.kb.episode_service import learn_and_store, recover_situation, situation_from_file
    from recall.kb.episodes import show_episode
    from recall.kb.memory import EpisodeStore
    from recall.kb.planner import plan_problem, validate
    from recall.kb.situations import RecoveryGoal

    console.rule("[bold]1. Nominal plan")
    result = plan_problem("cranfield")
    console.print(f"A* found a plan of {result.length} operations (cost {result.cost}, optimal: "
                  f"{result.optimal}) in {result.seconds:.2f} s, {result.expanded} nodes expanded.")
    for op in result.plan[:6]:
        console.print(f"   {op}")
    console.print(f"   ... {result.length - 6} more")

    console.rule("[bold]2. The simulated cell")
    report, rtf = _simulate(result.plan, [])
    console.print(f"Nominal run: {len(report.ops)} task operations, all completed: {report.completed}; "
                  f"{len(report.final_assembled)} components at their mate poses; {rtf:.0f}x real time.")
    report, _ = _simulate(result.plan, ["defective:sp1@cb1"], args.render)
    last = report.ops[-1]
    console.print(f"With the fault defective:sp1@cb1 the run stops at operation {len(report.ops)}, "
                  f"[bold]{last.op}[/bold]:")
    status = last.sensors.get("status") if isinstance(last.sensors, dict) else None
    peak = max(abs(row[2]) for row in last.ft) if last.ft else 0.0
    console.print(f"   {status or 'the operation did not complete'}; peak |Fz| {peak:.1f} N")
    if args.render:
        console.print(f"   picture of the cell saved to {args.render}")
    console.print("   Diagnosis: defective_assembly(Obj, sp1, cranfield, fix_1) -- the paper's Fig. 4.")

    console.rule("[bold]3. Learning from the operator's recovery (Figs. 5 and 7)")
    store_path = Path(args.store) if args.store else Path(tempfile.mkdtemp()) / "episodes.sqlite"
    engine, domain, situation = situation_from_file(str(TRAINING))
    with EpisodeStore(store_path) as store:
        t0 = time.perf_counter()
        episode, eid = learn_and_store(domain, situation, store)
        console.print(f"The {len(situation.demonstration)}-step demonstration was validated, generalized, "
                      f"abstracted and clustered in {time.perf_counter() - t0:.2f} s; stored as episode "
                      f"{eid} in {store_path}.")
        console.print(show_episode(episode), highlight=False)

        console.rule("[bold]4. Recovering from other failures with that one episode")
        examples = sorted(p for p in EXAMPLES.glob("*.kb") if p != TRAINING)
        ok = True
        for path in examples:
            engine, domain, s = situation_from_file(str(path))
            r, _ = recover_situation(engine, domain, s, store)
            check = validate(domain, s.failure, r.plan) if r.solved else None
            valid = bool(check) and RecoveryGoal.of(domain, s).reached(check.final_state)
            ok &= valid
            console.print(f"   {path.stem:<22} {'valid' if valid else 'FAILED':<6} plan of {r.length:2d} steps, "
                          f"{r.expanded:5d} nodes, {r.seconds:.2f} s")
    return 0 if ok else 1


def _simulate(plan: list[str], faults: list[str], render: str | None = None):
    from recall.kb.cell_data import expand, layout_facts, make_engine
    from recall.sim.cell import Cell
    from recall.sim.executor import run_task_ops
    from recall.sim.faults import parse_faults
    from recall.sim.layout import CellLayout

    engine = make_engine()
    layout = CellLayout.from_facts(layout_facts(engine))
    cell = Cell(layout, parse_faults(faults), seed=1)
    t0 = time.perf_counter()
    report = run_task_ops(cell, [(op, expand(engine, op)) for op in plan])
    wall = time.perf_counter() - t0
    if render:
        from recall.sim.render import save_png
        save_png(cell.snapshot(), render)
    data = report.to_json()
    return _Report(report, data), data.get("sim_seconds", 0) / max(wall, 1e-9)


class _Report:
    """The parts of a run report the demo prints."""

    class _Op:
        def __init__(self, d: dict) -> None:
            self.op = d["op"]
            self.sensors = d.get("sensors", {})
            self.ft = d.get("ft", [])

    def __init__(self, report, data: dict) -> None:
        self.completed = report.completed
        self.ops = [self._Op(d) for d in data["ops"]]
        self.final_assembled = data.get("final", {}).get("assembled", [])
