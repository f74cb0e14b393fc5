"""`recall campaign`: N products in a row under the supervisor, on one episode
store, each with one random fault (kind, place, seat, operation; or
--faults-per-product K of them) drawn from the simulator's fault kinds, in
plans of several assembly orders with random excursions. It reports completion, detection and diagnosis accuracy against
the injected truth, recoveries by episode / operator / planner, the operator
interventions per product (the learning curve) and recovery times.

The store is a fresh temporary one unless --store is given (the learning
curve then starts from what it holds). --operator defaults to planner: recall's
complete planner plays the expert the first time a failure family is met.

--json keys: products, completed, no_recovery, faults_injected,
failures_during_recoveries, failures, faults_acted, detected,
diagnosis_correct, recovered_by ({episode, operator, planner, search, none}),
interventions_by_product, families, later_failures_from_episodes ([from
episodes, all]), belief_matches_after_recoveries ([matching, all]), crashes,
recovery_seconds, recovery_seconds_by (the median per recovered_by),
planning_seconds_by (the same, to the recovery's steps only: the cell's motions left out),
supervisor_overhead, wall_seconds, runs (one per product),
episodes_not_stored (recoveries learned but refused by the store: exit 6
instead of 0), store_error (the first refusal, or null), store (its path),
interrupted (true in the partial report printed when Ctrl-C or SIGTERM
stopped the campaign: exit 130 or 143).
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path
from typing import Any

from . import exitcodes, options
from .cell_wiring import OPERATOR_HELP, UsageError

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "every product completed"),
    (exitcodes.FAILED, "some product was not completed"),
    (exitcodes.USAGE, "bad input: nothing run; or the memory budget reached (--memory): the products done so far "
                      "are reported first"),
    (exitcodes.NOT_STORED, "every product completed, but a learned episode could not be stored"),
    (exitcodes.CELL_LOST, "the remote cell (--cell) was lost: the campaign stopped; the products done before are "
                          "reported"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("campaign", help="many faulted products in a row: the learning curve",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    options.add_product_runs(p)
    options.add_problem(p)
    options.add_seed(p, 0)
    p.add_argument("--operator", metavar="MODE", default="planner", help=OPERATOR_HELP + "; default planner")
    options.add_store(p, temporary=True)
    options.add_kb(p)
    options.add_order(p)
    options.add_heuristic(p)
    options.add_cell(p)
    options.add_memory(p)
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .cell_wiring import close_cell
    remote: list[Any] = []          # the remote cell (--cell), closed whatever happens
    try:
        return _run_campaign(args, remote)
    finally:
        for cell in remote:
            close_cell(cell)


def _run_campaign(args: argparse.Namespace, remote: list[Any]) -> int:
    from recall.kb.episodes import EpisodeStore, StoreError
    from recall.kb.supervision import CampaignError, SupervisedCampaign
    from recall.lang import RecallError, writeq
    from recall.lang.memory import out_of_memory
    from recall.sim.opcua.errors import CellLost

    from .cell_wiring import (
        CellWiring,
        cell_lost,
        demonstrator_for,
        fired,
        plan_names,
        product_runs,
        remote_cell,
        store_location,
        unstored,
        warn_unstored,
    )

    quiet = getattr(args, "quiet", False)
    if not options.apply_memory(args):
        return exitcodes.USAGE
    try:
        kinds = product_runs(args)
        if args.operator == "ask":
            raise UsageError("--operator ask is for one product (recall supervise); a campaign needs "
                             "planner, none, scripted or a demonstration file")
        store_path = store_location(args.store) if args.store is not None else None
        operator = demonstrator_for(args.operator, False)
        wiring = CellWiring(args.kb)
        problem = wiring.problem(args.problem)
        remote += [c for c in [remote_cell(args)] if c is not None]
        if remote and not remote[0].simulated:
            raise UsageError(f"--cell {args.cell}: the cell has no Simulation object, so it cannot be given each "
                             f"product's faults: a campaign needs a simulated cell (recall cell serve)")
        if store_path is None:      # made once the input is known good: named in the report and --json
            store_path = Path(tempfile.mkdtemp(prefix="recall-campaign-")) / "episodes.sqlite"
    except (UsageError, CampaignError, RecallError, OSError, MemoryError) as e:
        print(f"recall campaign: {options.error_text(e)}", file=sys.stderr)
        return exitcodes.USAGE

    def make_cell(specs: list[str], seed: int, plan: list[Any]) -> Any:
        faults = wiring.faults(specs, problem, plan_names([writeq(op) for op in plan]))
        if remote:              # checked here against the plan, then given to the cell for its next Reset
            return remote[0].configure(specs, seed)
        return wiring.cell(faults, seed)

    try:
        with EpisodeStore(store_path) as store:
            camp = SupervisedCampaign(make_cell, fired, wiring.engine, store, operator, kinds, problem,
                                      order=args.order, heuristic=args.heuristic,
                                      faults_per_product=args.faults_per_product)
            try:
                report = _run(camp, args, quiet)
            except KeyboardInterrupt as exc:
                return interrupted(camp, args, store_path, exc)
            except CellLost as exc:
                lost_report(camp, args, store_path, exc)
                return cell_lost("recall campaign", exc)
            except Exception as exc:
                if not out_of_memory(exc):
                    raise
                return interrupted(camp, args, store_path, exc)
    except StoreError as e:
        print(f"recall campaign: {e}", file=sys.stderr)
        return exitcodes.USAGE
    lost = unstored(report.failures())
    data = {**report.to_json(), "episodes_not_stored": len(lost), "store_error": (lost or [None])[0],
            "store": str(store_path), "interrupted": False}
    if args.plot:
        plot_learning_curve(report, args.plot)
    if args.json:
        print(json.dumps(data))
    elif not quiet:
        print_report(data, args.plot, store_path)
    warn_unstored("recall campaign", lost)
    if data["completed"] != data["products"]:
        return exitcodes.FAILED
    return exitcodes.NOT_STORED if lost else exitcodes.OK


def interrupted(camp: Any, args: argparse.Namespace, store_path: Path, exc: BaseException) -> int:
    """Ctrl-C or SIGTERM: the products finished so far, reported as a whole
    campaign's (--json: with "interrupted": true), and where the store
    keeping what they learned is; then 130 (143 for SIGTERM). The product
    being run when the signal came is not in the report; the store holds
    every episode written before it (a write under way is rolled back).
    The memory budget reached (`exc` not a KeyboardInterrupt) is reported
    alike, then resource_error(memory) and exit 2."""
    import signal

    from recall.lang.memory import exceeded_message
    report = getattr(camp, "report", None)
    done = len(report.products) if report is not None else 0
    if report is not None:
        from .cell_wiring import unstored
        lost = unstored(report.failures())
        data = {**report.to_json(), "episodes_not_stored": len(lost), "store_error": (lost or [None])[0],
                "store": str(store_path), "interrupted": True}
        if args.json:
            print(json.dumps(data))
        elif not getattr(args, "quiet", False) and done:
            print_report(data, None, store_path)
    if not isinstance(exc, KeyboardInterrupt):
        print(f"recall campaign: {exceeded_message()}; stopped after {done} of {args.products} products; the "
              f"episodes learned are in {store_path}", file=sys.stderr)
        return exitcodes.USAGE
    signum = getattr(exc, "signum", signal.SIGINT)
    said = "interrupted" if signum == signal.SIGINT else f"terminated ({signal.Signals(signum).name})"
    print(f"recall campaign: {said} after {done} of {args.products} products; the episodes learned "
          f"are in {store_path}", file=sys.stderr)
    return exitcodes.TERMINATED if signum == signal.SIGTERM else exitcodes.INTERRUPTED


def lost_report(camp: Any, args: argparse.Namespace, store_path: Path, lost: Any) -> None:
    """The remote cell lost: the products finished before it, reported as a
    whole campaign's (--json: with "cell_lost", what was running)."""
    report = getattr(camp, "report", None)
    if report is None:
        return
    from .cell_wiring import unstored
    failed = unstored(report.failures())
    data = {**report.to_json(), "episodes_not_stored": len(failed), "store_error": (failed or [None])[0],
            "store": str(store_path), "interrupted": False, "cell_lost": lost.to_json()}
    if args.json:
        print(json.dumps(data))
    elif not getattr(args, "quiet", False) and report.products:
        print_report(data, None, store_path)


def _run(camp: Any, args: argparse.Namespace, quiet: bool) -> Any:
    from . import progress
    with progress.bar("campaign", args.products, enabled=progress.wanted(args.json, quiet)) as bar:
        def shown(info: dict[str, Any]) -> None:
            if bar is not None:
                bar({"done": info["product"], "total": info["of"],
                     "item": f"{info['fault']} {'ok' if info['completed'] else 'NOT completed'}"})
        return camp.run(args.products, args.seed, shown if bar is not None else None)


def learning_curve(report: Any) -> tuple[list[int], list[int], list[int]]:
    """(product index, cumulative interventions, cumulative recoveries from episodes)."""
    xs, inter, epi = [], [], []
    a = b = 0
    for p in report.products:
        a += p.interventions
        b += sum(f.recovered_by == "episode" for f in (p.result.failures if p.result else []))
        xs.append(p.index)
        inter.append(a)
        epi.append(b)
    return xs, inter, epi


def recovery_times(report: Any) -> dict[str, tuple[list[int], list[float]]]:
    """recovered_by -> (product index, recovery seconds) of each recovered failure."""
    out: dict[str, tuple[list[int], list[float]]] = {}
    for p in report.products:
        for f in p.result.failures if p.result else []:
            if f.recovered_by != "none":
                xs, ys = out.setdefault(f.recovered_by, ([], []))
                xs.append(p.index)
                ys.append(f.recovery_seconds)
    return out


def plot_learning_curve(report: Any, path: str) -> None:
    """Two panels over the products: the interventions and the recoveries
    from episodes (cumulative), and each recovery's time by who found it
    (an episode, the operator, the planner as expert, the search)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    xs, inter, epi = learning_curve(report)
    fig, (ax, times) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax.step(xs, inter, where="post", label="operator / planner-as-expert interventions (cumulative)")
    ax.step(xs, epi, where="post", label="failures recovered from episodes (cumulative)")
    ax.set_ylabel("count")
    ax.set_title(f"learning curve: {len(xs)} products, {len(report.families())} failure families")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    for by, (px, secs) in sorted(recovery_times(report).items()):
        times.scatter(px, secs, s=14, label=f"recovered by {by}")
    times.set_yscale("log")
    times.set_ylabel("recovery time (s)")
    times.set_xlabel("product")
    times.grid(alpha=0.3)
    if times.collections:
        times.legend(loc="upper right", fontsize=8)
    times.xaxis.set_major_locator(MaxNLocator(integer=True))
    fig.tight_layout()
    from recall.sim.output import write_replacing
    try:
        write_replacing(path, lambda tmp: fig.savefig(tmp, dpi=100))     # whole or not at all, never through a link
    finally:
        plt.close(fig)


def print_report(data: dict, plot: str | None, store: Path) -> None:
    n = data["products"]
    print(f"products completed: {data['completed']}/{n}; stopped as no recovery exists: {data['no_recovery']}; "
          f"crashes: {data['crashes']}")
    print(f"failures: {data['failures']}; faults that acted: {data['faults_acted']}, detected "
          f"{data['detected']}, diagnosed correctly {data['diagnosis_correct']}")
    rb = data["recovered_by"]
    print(f"recovered by episode {rb['episode']}, operator {rb['operator']}, planner {rb['planner']}; "
          f"not recovered {rb['none']}")
    later, later_n = data["later_failures_from_episodes"]
    print(f"failure families met: {data['families']}; interventions: {sum(data['interventions_by_product'])}; "
          f"later failures of a demonstrated family recovered from episodes: {later}/{later_n}")
    ok, m = data["belief_matches_after_recoveries"]
    print(f"belief matches the sensors after {ok}/{m} recoveries; supervisor overhead "
          f"{100 * data['supervisor_overhead']:.1f} % of the supervised wall time")
    print("interventions by product: " + " ".join(str(x) for x in data["interventions_by_product"]))
    medians = [f"{by} {secs:.3f} s" for by, secs in data["recovery_seconds_by"].items() if secs is not None]
    if medians:
        print("median recovery time: " + ", ".join(medians))
    medians = [f"{by} {secs:.3f} s" for by, secs in data["planning_seconds_by"].items() if secs is not None]
    if medians:
        print("median time to the recovery's steps (before the cell moves): " + ", ".join(medians))
    print(f"wall {data['wall_seconds']:.1f} s; store {store}" + (f"; learning curve plotted to {plot}" if plot else ""))
