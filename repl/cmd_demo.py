"""`recall demo`: the paper's story on the simulated cell, under the supervisor.

1. Product 1, nominal: the Cranfield assembly planned (A*, optimal) and run
   on the cell, every operation monitored.
2. Product 2, the Fig. 4 fault (a flaw in the side plate at the cross bar's
   seat): the supervisor detects it from the sensors, diagnoses it from the
   readings, finds no episode, and asks the operator; the scripted operator
   shows the Fig. 5 demonstration, which runs on the cell and is learned as
   an episode (its Fig. 7 skeleton is printed); the product is completed.
3. Products 3 and on: other faults of that family -- other defective
   components, other failed operations (the failure situations shipped in
   kb/situations/) -- recovered from that one episode with no operator, each
   product completed on the cell.

Everything printed is computed by the run. The episode store is a temporary
file unless --store is given. With --json the story is not printed: one
JSON object of what the run computed is (see docs/cli.md for its keys).

--list-files runs nothing: it prints the absolute paths of the shipped
product, demonstration and situation files inside the installed package,
one per line (with --json, {products, demonstrations, situations}), for the
commands that take a file: `recall learn "$(recall demo --list-files | grep
fig4_defective_sp1)"`.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from . import exitcodes, options

TRAINING = "fig4_defective_sp1"


EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "every product completed"),
    (exitcodes.FAILED, "some product was not completed"),
    (exitcodes.USAGE, "bad input: a bad --store, an unwritable --render"),
    (exitcodes.NOT_STORED, "every product completed, but a learned episode could not be stored"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="the paper's story: supervise, fail, learn from a demonstration, recover",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_store(p, temporary=True)
    p.add_argument("--render", metavar="FILE.png", help="save a picture of the cell at the Fig. 4 failure")
    options.add_seed(p, 1)
    p.add_argument("--list-files", action="store_true",
                   help="print the shipped product, demonstration and situation files' paths and exit")
    options.add_json(p)
    p.set_defaults(func=run)


SHIPPED_DIRS = ("products", "demonstrations", "situations")


def shipped_files() -> dict[str, list[str]]:
    """The absolute paths of the shipped .kb files of each of SHIPPED_DIRS."""
    from recall.kb import KB_DIR
    return {d: sorted(str(p.resolve()) for p in (KB_DIR / d).glob("*.kb")) for d in SHIPPED_DIRS}


def situation_runs() -> list[tuple[str, list[Any], str]]:
    """(name, plan up to and including the failed operation, the fault that
    makes it fail) of each shipped situation whose failure is a defective
    assembly, the Fig. 4 one first. The fault is the diagnosis' ground truth:
    the component it names is flawed at the seat of the failed operation's."""
    from recall.kb import KB_DIR, load_situation
    from recall.lang import Engine, writeq
    from recall.lang.terms import Struct, Var, resolve, to_list

    out = []
    for path in sorted((KB_DIR / "situations").glob("*.kb"), key=lambda p: (p.stem != TRAINING, p.stem)):
        e = Engine()
        load_situation(e, str(path))        # data, never run
        i, d, f, plan = Var(), Var(), Var(), Var()
        for _ in e.run(Struct("failure_situation", (i, Var(), d, f))):
            diag, failed = resolve(d), resolve(f)
            if getattr(diag, "name", "") != "defective_assembly" or getattr(failed, "name", "") != "assemble":
                continue
            for _ in e.run(Struct("plan_before_failure", (resolve(i), Var(), plan))):
                before = to_list(resolve(plan)) or []
                fault = f"defective:{writeq(diag.args[1])}@{writeq(failed.args[3])}"
                out.append((path.stem, before + [failed], fault))
                break
    return out


class _Recorder:
    """Keeps the supervisor's events that the demo prints, and passes them
    on to the progress bar of the run (None when none is shown)."""

    def __init__(self, view: Any = None) -> None:
        self.learned: list[tuple[Any, int]] = []
        self.view = view

    def __call__(self, info: dict[str, Any]) -> None:
        if self.view is not None:
            self.view(info)
        if info["event"] == "learned":
            self.learned.append((info["episode"], info["id"]))

    def run(self, sup: Any, ops: list[Any]) -> Any:
        """`sup.run(ops)` with the bar on the terminal meanwhile."""
        if self.view is None:
            return sup.run(ops)
        self.view.start()
        try:
            return sup.run(ops)
        finally:
            self.view.stop()


def run(args: argparse.Namespace) -> int:

    from recall.lang import RecallError

    if args.list_files:
        files = shipped_files()
        print(json.dumps(files, indent=2) if args.json else "\n".join(f for d in SHIPPED_DIRS for f in files[d]))
        return exitcodes.OK

    from .cell_wiring import UsageError, store_location
    from .output_paths import writable
    from .progress import stdout_console
    console = stdout_console(highlight=False, quiet=args.json)
    temporary = None
    try:
        if args.render:
            writable(args.render, "--render", (".png",))
        store_path = store_location(args.store) if args.store is not None else None
        if store_path is None:
            temporary = Path(tempfile.mkdtemp(prefix="recall-demo-"))
            store_path = temporary / "episodes.sqlite"
        return _demo(args, console, store_path)
    except (UsageError, RecallError, OSError) as exc:
        print(f"recall demo: {exc}", file=sys.stderr)
        if temporary is not None:           # bad input: nothing to keep
            import shutil
            shutil.rmtree(temporary, ignore_errors=True)
        return exitcodes.USAGE


def _demo(args: argparse.Namespace, console: Any, store_path: Path) -> int:
    from rich.console import Console

    from recall.kb.episodes import DemonstrationBook, EpisodeStore, shipped_files, show_episode
    from recall.kb.supervision import NoDemonstrator, ScriptedDemonstrator, Supervisor
    from recall.lang import writeq

    from . import progress
    from .cell_wiring import CellWiring, score_truth, unstored, warn_unstored
    from .supervise_view import SuperviseView

    def recorder() -> _Recorder:
        """The story is printed after each run; meanwhile a bar over its plan."""
        shown = progress.wanted_for(args)
        return _Recorder(SuperviseView(console=Console(quiet=True)) if shown else None)

    t_start = time.perf_counter()
    wiring = CellWiring()
    runs = situation_runs()
    all_done = True
    lost: list[str] = []            # why each learned episode the store refused was not stored
    with EpisodeStore(store_path) as store:
        console.rule("[bold]Product 1: nominal")
        cell = wiring.cell([], args.seed)
        rec = recorder()
        sup = Supervisor(cell, engine=wiring.engine, store=store, demonstrator=NoDemonstrator(), progress=rec)
        t0 = time.perf_counter()
        plan = sup.nominal_plan()
        problem = sup.problem          # the kb's default problem: the paper's Cranfield product
        t_plan = time.perf_counter() - t0
        planned = sup.search(sup.init)
        r = rec.run(sup, plan)
        all_done &= r.completed
        lost += unstored(r.failures)
        mates_on = sum(cell.presence()['mates'].values())
        console.print(f"A* planned {len(plan)} task operations in {t_plan:.2f} s (optimal: {planned.optimal}); "
                      f"the supervisor dispatched {r.ops_executed}, every elementary operation monitored: "
                      f"{len(r.failures)} failures, completed: {r.completed} ({mates_on} mate sensors on); "
                      f"cell clock {r.sim_seconds:.0f} s in {r.wall_seconds:.1f} s of wall time.")
        report: dict[str, Any] = {
            "problem": r.problem, "plan_length": len(plan), "plan_cost": planned.cost,
            "proved_optimal": planned.optimal, "plan_seconds": round(t_plan, 4),
            "expanded": planned.expanded, "mate_sensors_on": mates_on,
            "runs": [_run_json(1, "nominal", None, len(plan), r, [])]}

        name, prefix, fault = runs[0]
        console.rule(f"[bold]Product 2: the Fig. 4 fault ({fault})")
        rec = recorder()
        cell = wiring.cell(wiring.faults([fault], problem), args.seed)
        operator = ScriptedDemonstrator(DemonstrationBook(shipped_files()))
        sup = Supervisor(cell, engine=wiring.engine, store=store, demonstrator=operator, progress=rec)
        before = store.count()
        r = rec.run(sup, prefix)
        score_truth(cell, r)
        all_done &= r.completed
        lost += unstored(r.failures)
        if args.render:
            from recall.sim.render import save_png
            save_png(cell.snapshot(), args.render)
        console.print(f"The plan of {name} ({len(prefix) - 1} operations before {writeq(prefix[-1])}) runs on "
                      "the cell.")
        for f in r.failures:
            _print_failure(console, f, episodes_before=before)
        for episode, eid in rec.learned:
            console.print(f"Learned from the demonstration: episode {eid}, generalized, abstracted and clustered "
                          "(Fig. 7):")
            console.print(show_episode(episode))
        console.print(f"Product completed: {r.completed}; {r.ops_executed} task operations; belief matches the "
                      f"sensors: {r.belief_matches_sensors}.")
        if args.render:
            console.print(f"Picture of the cell at the end of product 2: {args.render}")
        report["runs"].append(_run_json(2, name, fault, len(prefix), r, [eid for _, eid in rec.learned]))

        console.rule("[bold]Products 3 and on: other faults of the family, no operator")
        for k, (name, prefix, fault) in enumerate(runs[1:], start=3):
            cell = wiring.cell(wiring.faults([fault], problem), args.seed + k)
            rec = recorder()
            sup = Supervisor(cell, engine=wiring.engine, store=store, demonstrator=NoDemonstrator(), progress=rec)
            r = rec.run(sup, prefix)
            score_truth(cell, r)
            all_done &= r.completed
            lost += unstored(r.failures)
            f = r.failures[0] if r.failures else None
            how = (f"{f.op} failed; diagnosed {f.diagnosis} (confidence {f.confidence:.2f}); recovered by "
                   f"{f.recovered_by}" + (f" {f.episode}" if f.episode else "") +
                   f" in {len(f.recovery_plan)} steps ({f.recovery_seconds:.2f} s)") if f else "no failure"
            console.print(f"Product {k} ({name}, fault {fault}): {how}; "
                          f"{'completed' if r.completed else 'NOT completed'}, {r.ops_executed} operations, "
                          f"{len(r.failures)} failure(s).")
            report["runs"].append(_run_json(k, name, fault, len(prefix), r, []))
        episodes = store.count()
    wall = time.perf_counter() - t_start
    console.print(f"Episode store: {store_path}; demo wall time {wall:.1f} s.")
    code = exitcodes.FAILED if not all_done else exitcodes.NOT_STORED if lost else exitcodes.OK
    if args.json:
        report.update({"episodes_in_store": episodes, "store": str(store_path), "render": args.render,
                       "wall_seconds": round(wall, 4), "exit_code": code, "episodes_not_stored": len(lost),
                       "store_error": (lost or [None])[0]})
        print(json.dumps(report))
    warn_unstored("recall demo", lost)
    return code


def _run_json(product: int, situation: str, fault: str | None, ops: int, r: Any,
              learned: list[int]) -> dict[str, Any]:
    """One product of the demo: the fault injected, what the supervisor saw,
    diagnosed and did about it, and the outcome."""
    return {"product": product, "situation": situation, "fault_injected": fault, "plan_given_ops": ops,
            "completed": r.completed, "ops_executed": r.ops_executed,
            "belief_matches_sensors": r.belief_matches_sensors, "sim_seconds": round(r.sim_seconds, 4),
            "wall_seconds": round(r.wall_seconds, 4), "learned_episodes": learned,
            "failures": [{"op": f.op, "elementary": f.elementary, "expectation": f.expectation,
                          "diagnosis": f.diagnosis, "confidence": round(f.confidence, 3), "truth": f.truth,
                          "recovered_by": f.recovered_by, "episode": f.episode,
                          "recovery_steps": len(f.recovery_plan), "recovery_plan": f.recovery_plan,
                          "recovery_seconds": round(f.recovery_seconds, 4)} for f in r.failures]}


def _print_failure(console: Any, f: Any, episodes_before: int) -> None:
    console.print(f"[bold]{f.op}[/bold] fails at its elementary operation {f.elementary}: {f.expectation}.")
    console.print(f"Diagnosed from the readings: [bold]{f.diagnosis}[/bold] (confidence {f.confidence:.2f}); "
                  f"the injected fault was {', '.join(f.truth) or 'none'}.")
    if f.recovered_by == "operator":
        console.print(f"No stored episode fits ({episodes_before} in the store): the operator is asked and "
                      f"demonstrates {len(f.recovery_plan)} steps (Fig. 5), executed on the cell, monitored:")
        for i, op in enumerate(f.recovery_plan, 1):
            console.print(f"   {i:2d}. {op}")
    else:
        console.print(f"Recovered by {f.recovered_by}: {len(f.recovery_plan)} steps.")
