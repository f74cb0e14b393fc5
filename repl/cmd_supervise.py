"""`recall supervise`: run one product on the simulated cell to completion.

The supervisor plans the product (or takes --plan, a prefix completed by the
planner), dispatches each task operation through its frame's expansion,
monitors every elementary operation and checks the believed state against
the presence sensors after each task operation. A deviation is diagnosed
from the readings; the recovery is planned from the stored episode of
(failed operation, diagnosis), or demonstrated by the --operator when no
episode fits; it is executed on the cell, monitored (failures during it are
handled the same way), and a demonstrated recovery that worked is learned as
an episode. Then the nominal plan goes on, replanned where it no longer
applies. The injected faults are the cell's secret: they appear only as
`truth` in the report, for scoring.

On a store other supervisors share (a fleet), an episode another cell
stores for the failure's family while the operator is asked is used
instead: the recovery> prompt (--operator ask) ends and says so in one
line; the planner as expert and demonstration files are looked past
before and after (docs/cli.md, "Learning from another cell, live").
A supervisor about to ask claims the failure's family on the store; another
meeting the family then waits for its episode (up to $RECALL_CLAIM_WAIT
seconds, default 120) instead of asking too: one demonstration per family.

--json keys: problem, completed, ops_executed, failures (op, elementary,
expectation, diagnosis, diagnosis_class, confidence, truth, depth,
recovered_by (episode | operator | planner | search | none), episode, recovery_plan,
recovery_seconds, planning_seconds, learned_episode, belief_matches_sensors, message,
task_index, demonstrated, warnings, store_error, given_up, retrieved_by, learned_elsewhere,
waited_seconds, diagnosis_classes), belief_matches_sensors, wall_seconds,
physics_seconds, sim_seconds, stopped, replans, demon_errors (each error a
demon raised: the run went on; printed once per demon on stderr),
store_lost (null, or why the store could not be read for a retrieval: exit 8),
episode_stored (false when a recovery to be learned could not be stored:
exit 6 instead of 0), store_error.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from . import exitcodes, options
from .cell_wiring import OPERATOR_HELP, UsageError

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "the product completed (every mate sensor on)"),
    (exitcodes.FAILED, "the plan ran to its end but the product is not complete"),
    (exitcodes.USAGE, "bad input: nothing run, the store unchanged; or the memory budget reached (--memory)"),
    (exitcodes.UNRECOVERABLE, "the run was stopped: a failure nothing recovered, or no plan left to the goal"),
    (exitcodes.NO_RECOVERY, "no recovery exists (a part or resource it needs is missing)"),
    (exitcodes.NOT_STORED, "the product completed, but a learned episode could not be stored"),
    (exitcodes.CELL_LOST, "the remote cell (--cell) was lost during the run: the product stopped there"),
    (exitcodes.STORE_LOST, "the episode store could not be read for a retrieval during the run (a server away, "
                           "a file locked, past RECALL_STORE_TIMEOUT): the product stopped there"),
)


def register(sub: argparse._SubParsersAction) -> None:
    from recall.sim.faults import FAULT_HELP
    p = sub.add_parser("supervise", help="run one product on the cell, recovering from failures",
                       description=__doc__, epilog="fault specs (--fault, repeatable):\n" + FAULT_HELP,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    add_run_args(p)
    options.add_fault(p)
    p.add_argument("--plan", metavar="FILE", help="the plan to run (JSON or one op per line; a prefix is "
                                                  "completed by the planner); default: the planner's")
    p.add_argument("--render", metavar="FILE.gif", help="save an animated GIF of the run (or a PNG of its end)")
    options.add_order(p)
    options.add_heuristic(p)
    options.add_model(p)
    p.add_argument("--envelope", metavar="FILE.kb",
                   help="the F/T envelope file the monitor checks readings against (default: the shipped one), "
                        "read as data: ft_envelope/5 facts only")
    options.add_cell(p)
    options.add_memory(p)
    options.add_json(p)
    p.set_defaults(func=run)


def add_run_args(p: argparse.ArgumentParser) -> None:
    options.add_problem(p)
    options.add_seed(p, 0)
    options.add_store(p)
    p.add_argument("--operator", metavar="MODE", help=OPERATOR_HELP)
    options.add_kb(p)


def read_plan(path: str, whole: bool = True) -> Any:
    """The ops of a plan file: a list, or (not `whole`) an iterator that
    yields them as the plan is checked, so that a bad op is found without
    the rest of the file being split (the file is read, and an unreadable
    one refused, here)."""
    from . import cmd_sim
    try:
        ops = (op for op, _ in cmd_sim.iter_plan_lines(path))
        return list(ops) if whole else ops
    except cmd_sim.UsageError as e:
        raise UsageError(str(e)) from None


def run(args: argparse.Namespace) -> int:
    from .cell_wiring import close_cell
    if not options.apply_memory(args):
        return exitcodes.USAGE
    remote: list[Any] = []          # the remote cell (--cell), closed whatever happens
    try:
        return _run(args, remote)
    finally:
        for cell in remote:
            close_cell(cell)


def _run(args: argparse.Namespace, remote: list[Any]) -> int:
    from recall.kb.episodes import EpisodeStore, StoreError
    from recall.kb.supervision import Supervisor, SupervisorError
    from recall.lang import RecallError
    from recall.sim.opcua.errors import CellLost

    from .cell_wiring import (
        CellWiring,
        cell_lost,
        demonstrator_for,
        plan_names,
        remote_cell,
        score_truth,
        store_location,
        unstored,
        warn_unstored,
    )
    from .output_paths import writable
    from .supervise_view import SuperviseView

    quiet = getattr(args, "quiet", False)
    try:
        if args.render:
            writable(args.render, "--render", (".gif", ".png"))
        store_path = store_location(args.store)
        plan = read_plan(args.plan, whole=bool(args.fault)) if args.plan else None   # faults name its objects
        wiring = CellWiring(args.kb)
        args.problem = wiring.problem(args.problem)
        faults = wiring.faults(args.fault, args.problem, plan_names(plan) if plan and args.fault else None)
        interactive = sys.stdin.isatty() and sys.stdout.isatty()
        operator = demonstrator_for(args.operator, interactive)
        if getattr(operator, "name", "") == "ask" and args.json:
            raise UsageError("--operator ask needs the terminal: not with --json")
        gif = bool(args.render) and args.render.lower().endswith(".gif")
        remote += [c for c in [remote_cell(args)] if c is not None]
        cell = remote[0] if remote else wiring.cell(faults, args.seed, frames=gif)
        view = SuperviseView(live=getattr(operator, "name", "") != "ask", quiet=quiet or args.json)
        monitor, diagnoser = diagnosis_for(wiring.engine, args.model, args.envelope)
        sup = Supervisor(cell, engine=wiring.engine, demonstrator=operator, problem=args.problem, progress=view,
                         order=args.order, heuristic=args.heuristic, monitor=monitor, diagnoser=diagnoser)
        ops = sup.nominal_plan(plan)
    except (UsageError, SupervisorError, RecallError, OSError, MemoryError) as e:
        print(f"recall supervise: {options.error_text(e)}", file=sys.stderr)
        return exitcodes.USAGE
    except CellLost as e:                    # the remote cell went away while the supervisor set up
        return cell_lost("recall supervise", e)
    try:
        store = EpisodeStore(store_path)
    except StoreError as e:                  # before the run: bad input, nothing run
        print(f"recall supervise: {e}", file=sys.stderr)
        return exitcodes.USAGE
    try:
        with store:
            sup.store = store
            view.start()
            try:
                result = sup.run(ops)
            finally:
                view.stop()
        score_truth(cell, result)
        if args.render:
            from recall.sim.render import save_gif, save_png
            if gif:
                save_gif(cell.frames + [cell.snapshot()], args.render)
            else:
                save_png(cell.snapshot(), args.render)
    except StoreError as e:                  # during the run, outside a retrieval (which stops the run itself)
        print(f"recall supervise: the episode store was lost during the run: {e}", file=sys.stderr)
        return exitcodes.STORE_LOST
    except CellLost as e:
        if args.json:
            print(json.dumps(lost_report(sup, e)))
        return cell_lost("recall supervise", e)
    lost = unstored(result.failures)
    if args.json:
        print(json.dumps({**result.to_json(), "episode_stored": not lost, "store_error": (lost or [None])[0]}))
    elif not quiet:
        summary(view, result, args.render)
    warn_unstored("recall supervise", lost)
    warn_demons("recall supervise", result.demon_errors)
    if result.store_lost:
        print(f"recall supervise: the episode store was lost during the run: {result.store_lost}", file=sys.stderr)
    code = exit_code(result)
    return exitcodes.NOT_STORED if lost and code == exitcodes.OK else code


def lost_report(sup: Any, lost: Any) -> dict[str, Any]:
    """--json when the remote cell was lost: what the run had done, and where it stopped."""
    return {"problem": sup.problem, "completed": False, "ops_executed": sup.dispatch.ops_executed,
            "failures": [f.to_json() for f in sup.failures], "stopped": lost.message(),
            "cell_lost": lost.to_json()}


def diagnosis_for(engine: Any, model: str | None, envelope: str | None) -> tuple[Any, Any]:
    """The monitor and the diagnoser of --model/--envelope (None, None: the
    supervisor's own, on the shipped files). Each file is read as data in an
    engine of its own (kb.load.load_data_file), so nothing the kb holds
    mixes in; a missing file is a UsageError, a bad one the loader's error
    with its file:line."""
    if model is None and envelope is None:
        return None, None
    from recall.kb.diagnosis import Diagnoser, Monitor, load_envelope, load_model
    from recall.lang import Engine
    from recall.lang.consult import resolve_path
    for option, path in (("--model", model), ("--envelope", envelope)):
        if path is not None and not Path(resolve_path(path)).is_file():
            raise UsageError(f"{option} {path}: no such file")
    monitor = Monitor(engine, load_envelope(Engine(), resolve_path(envelope))) if envelope else Monitor(engine)
    return monitor, Diagnoser(engine, load_model(model) if model else None, monitor)


def exit_code(result: Any) -> int:
    if result.completed:
        return exitcodes.OK
    if result.store_lost:
        return exitcodes.STORE_LOST
    if result.no_recovery:
        return exitcodes.NO_RECOVERY
    if result.stopped:
        return exitcodes.UNRECOVERABLE
    return exitcodes.FAILED


def summary(view: Any, result: Any, render: str | None) -> None:
    n = len(result.failures)
    by: dict[str, int] = {}
    for f in result.failures:
        by[f.recovered_by] = by.get(f.recovered_by, 0) + 1
    view.print(f"{result.problem}: {'completed' if result.completed else 'NOT completed'}; "
               f"{result.ops_executed} task operations, {n} failure{'s' * (n != 1)}"
               + (f" ({', '.join(f'{v} by {k}' for k, v in sorted(by.items()))})" if by else "")
               + f"; belief matches the sensors: {result.belief_matches_sensors}")
    view.print(f"wall {result.wall_seconds:.2f} s, of which the cell's physics {result.physics_seconds:.2f} s; "
               f"cell clock {result.sim_seconds:.1f} s")
    if result.stopped:
        view.print(f"stopped: {result.stopped}")
    if render:
        view.print(f"run rendered to {render}")


def warn_demons(command: str, errors: list[str]) -> None:
    """Each demon that raised, once on stderr, with how often (the run went on)."""
    seen: dict[str, tuple[str, int]] = {}
    for msg in errors:
        key = msg.split(" raised an error")[0].split(", frame ")[0]
        first, n = seen.get(key, (msg, 0))
        seen[key] = (first, n + 1)
    for first, n in seen.values():
        more = f" (and {n - 1} more times)" if n > 1 else ""
        print(f"{command}: warning: {first}{more}", file=sys.stderr)
