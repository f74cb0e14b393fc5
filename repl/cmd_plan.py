"""`recall plan`: the nominal plan of a problem, by A* over the kb's operators.
"""
from __future__ import annotations

import argparse
import sys
from typing import Any

from . import exitcodes, options

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "a plan was found"),
    (exitcodes.FAILED, "no plan: the problem is unsolvable or the search gave up"),
    (exitcodes.USAGE, "bad input: an unknown problem, a bad kb file or operator, an unwritable --render; "
                      "or the memory budget reached (--memory)"),
)


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "plan", help="plan a problem with the kb's operators (A*, optimal)",
        description="Best-first (A*) forward search over the task-level operators of the kb, "
                    "with its cost_estimate/3 and equivalent-state knowledge. Prints the plan, "
                    "its cost and the search figures. A search that reaches the memory budget "
                    "(--memory) stops with resource_error(memory), exit 2.")
    options.add_problem(p)
    options.add_kb(p)
    p.add_argument("--strategy", choices=("astar", "dfs", "bfs"), default="astar",
                   help="astar (optimal, default), dfs (the paper's depth-first heuristic "
                        "strategy) or bfs (no estimate)")
    options.add_heuristic(p)
    p.add_argument("--max-expansions", type=options.at_least(1), default=None, metavar="N",
                   help="give up after N expanded nodes")
    p.add_argument("--render", metavar="FILE.png",
                   help="draw the plan as a timeline of the grippers, pallets, fixture and feeders")
    options.add_memory(p)
    options.add_json(p)
    p.set_defaults(func=run)


def _load(args: argparse.Namespace) -> Any:
    """The engine and its domain. Their modules and objects last the run:
    made with the collector paused, which would trace them for nothing."""
    from recall.lang.memory import gc_paused

    with gc_paused():
        from recall.kb import OperatorError, load_engine
        from recall.kb.planning import PlanningError, domain_for
        from recall.lang import RecallError

        try:
            engine = load_engine(args.kb)
            domain = domain_for(engine)
            domain.disk_cache = True          # an engine of files only: its ground tasks may be kept
        except (RecallError, OperatorError, PlanningError, OSError, MemoryError) as e:
            raise _Usage(options.error_text(e)) from None
    return engine, domain


class _Usage(Exception):
    pass


def run(args: argparse.Namespace) -> int:
    from recall.lang.memory import gc_paused

    with gc_paused():                     # modules, which last the run (see _load)
        from recall.kb.planning import PlanningError, default_problem, plan_search, problem_of
        from recall.lang import RecallError

    from .output_paths import writable

    if not options.apply_memory(args):
        return exitcodes.USAGE
    try:
        if args.render:
            writable(args.render, "--render", (".png",))
        engine, domain = _load(args)
        if args.problem is None:
            args.problem = default_problem(engine)
        init, goal = problem_of(engine, domain, args.problem)
    except (_Usage, PlanningError, RecallError) as e:
        print(f"recall plan: {e}", file=sys.stderr)
        return 2
    from .progress import status, wanted

    def render(info: dict[str, Any]) -> str:
        f = f" best f {info['f']:g}," if "f" in info else ""
        return (f"{info['expanded']} expanded, {info['generated']} generated,{f} "
                f"{info.get('nodes_per_s', 0):,.0f} nodes/s")
    try:
        with status(f"planning {args.problem}", render,
                    enabled=wanted(args.json, getattr(args, "quiet", False))) as progress:
            result = plan_search(domain, init, goal, args.strategy, problem=args.problem, progress=progress,
                            progress_every=25, max_expansions=args.max_expansions,
                                 heuristic=args.heuristic)
    except (PlanningError, RecallError, MemoryError) as e:
        print(f"recall plan: {options.error_text(e)}", file=sys.stderr)
        return exitcodes.USAGE
    if args.render and result.solved:
        from .plan_render import save_timeline, timeline
        opt = "optimal" if result.optimal else "not proven optimal"
        save_timeline(timeline(engine, domain, init, result.steps,
                               f"recall plan {args.problem}: {result.length} operations ({opt})"), args.render)
    if args.json:
        data = result.to_json()
        if args.render:
            data["render"] = args.render if result.solved else None
        import json  # only when --json asks for it
        print(json.dumps(data))
    else:
        _print(result)
        if args.render and result.solved:
            print(f"plan timeline saved to {args.render}")
    return 0 if result.solved else 1


def _print(result: Any) -> None:
    from rich.table import Table

    from .progress import stdout_console

    c = stdout_console()
    if not result.solved:
        c.print(f"[red]no plan[/red] for {result.problem} "
                f"({result.expanded} expanded, {result.generated} generated, {result.seconds:.2f} s)")
        return
    t = Table(title=f"recall plan {result.problem}: {result.length} operations")
    t.add_column("#", justify="right")
    t.add_column("operation")
    t.add_column("operator", style="dim")
    for i, step in enumerate(result.steps, 1):
        t.add_row(str(i), step.text(), step.operator.name)
    c.print(t)
    opt = "optimal (admissible cost_estimate)" if result.optimal else "not proven optimal"
    c.print(f"cost {result.cost:g}, {opt}; initial estimate {result.initial_estimate}; "
            f"{result.expanded} expanded, {result.generated} generated, {result.seconds:.3f} s "
            f"[{result.strategy}]")
