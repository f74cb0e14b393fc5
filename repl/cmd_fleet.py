"""`recall fleet`: N supervisors as N processes, each with its own
simulated cell, sharing one episode store -- a failure family demonstrated
on one cell is recovered from its episode on every other.

The M products are those `recall campaign --products M --seed S` runs (the
same plans, faults and cell seeds), dealt round robin to the cells (cell 1
runs products 1, N+1, ...). Each cell is a process of its own, with its own
connection to the store: SQLite (a path) or PostgreSQL (a postgresql://
URL, printed with its password as ***). Every episode is written in one
transaction; two cells learning one family at once end with one episode
whose record counts both (docs/cli.md: the store's concurrency rule).
--operator defaults to planner (recall's complete planner as the expert);
ask is refused (a fleet runs unattended: N processes, no terminal for any
of them; a person demonstrating beside a fleet runs `recall supervise
--operator ask` on the same store, and is told there when a cell of the
fleet learns the family first).

--json keys: cells, products, completed, no_recovery (products stopped
because no recovery exists), crashes, store_lost (products
stopped because a retrieval could not read the store: exit 8), failures, families
(distinct failed-operation class x diagnosis class met), interventions
(operator or planner-as-expert demonstrations), interventions_by_cell,
interventions_by_family (demonstrations per family met), waited_for_another_cell
(failures that waited for another cell's demonstration of the family: a cell
about to demonstrate claims the family on the store, one that meets it then
waits for its episode instead of demonstrating too),
recovered_by ({episode, operator, planner, search, none}), episodes_stored
(learns that stored a new episode), merged (learns merged into a stored
one), wall_seconds, products_per_hour (completed per hour of wall time).

--cell URL, repeated: one remote simulated cell per URL (`recall cell
serve`), each driven over OPC UA by a process of its own, given each
product's faults and seed as `recall campaign --cell` gives them; a cell
lost stops its process (exit 7), the others run on.

--plot FILE.png: the interventions (cumulative) against the products ended,
over the whole fleet, beside those of one cell alone running the same
products on a private temporary store (run after the fleet, for the plot).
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
    (exitcodes.FAILED, "some product was not completed, or a cell stopped (the message says why)"),
    (exitcodes.USAGE, "bad input, nothing run: an option, the store (unreachable, a wrong password, not a store, "
                      "a newer schema, psycopg missing), the plot's path"),
    (exitcodes.NOT_STORED, "every product completed, but a learned episode could not be stored"),
    (exitcodes.CELL_LOST, "a remote cell (--cell) was lost during the run: its cell stopped there (named on "
                          "stderr, with the task operation that was running); the other cells ran on"),
    (exitcodes.STORE_LOST, "the episode store could not be read during the run (past RECALL_STORE_TIMEOUT): "
                           "products or cells stopped there, each named on stderr; the store holds every "
                           "episode written whole"),
)


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fleet", help="N supervised cells as N processes sharing one episode store",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--cells", type=options.at_least(1), metavar="N",
                   help="how many cells (with --cell: as many as URLs, which it may repeat)")
    options.add_product_runs(p)
    options.add_problem(p)
    options.add_seed(p, 0)
    p.add_argument("--operator", metavar="MODE", default="planner", help=OPERATOR_HELP + "; default planner")
    options.add_store(p)
    options.add_kb(p)
    options.add_cell(p, many=True)
    options.add_json(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from recall.kb.episodes import EpisodeStore, StoreError
    from recall.kb.supervision import CampaignError
    from recall.lang import RecallError

    from .cell_wiring import CellWiring, demonstrator_for, product_runs, store_location
    from .fleet_run import FleetConfig, run_fleet

    try:
        args.cells = fleet_size(args)
        kinds = product_runs(args)
        if args.operator == "ask":
            raise UsageError("--operator ask: a fleet runs unattended; give planner, none, scripted or a "
                             "demonstration file (a person demonstrates beside the fleet with `recall supervise "
                             "--operator ask --store` on its store, told there when a cell learns the family first)")
        location = store_location(args.store)
        demonstrator_for(args.operator, False)           # checked here, made again in each cell
        wiring = CellWiring(args.kb)
        problem = wiring.problem(args.problem)
        check_remote_cells(args)
        with EpisodeStore(location) as store:            # reachable, a store, writable: before any cell runs
            before = store.count()
            where = store.location()
    except (UsageError, CampaignError, StoreError, RecallError, OSError) as e:
        print(f"recall fleet: {options.error_text(e)}", file=sys.stderr)
        return exitcodes.USAGE

    config = FleetConfig(args.cells, args.products, args.seed, kinds, args.operator, location,
                         args.faults_per_product, problem, list(args.kb or []),
                         remote=[remote_cell_options(args, url) for url in args.cell or []])
    quiet = getattr(args, "quiet", False) or args.json
    shown = None if quiet else (lambda n, p: print(
        f"product {p['product']} (cell {p['cell'] + 1}): {'ok' if p['completed'] else 'NOT completed'}, "
        f"{p['interventions']} intervention(s) [{n}/{args.products}]", file=sys.stderr))
    result = run_fleet(config, wiring, problem, shown)
    data = result.to_json()
    stopped = [c for c in result.cells if c["error"]]
    for c in stopped:
        print(f"recall fleet: cell {c['cell'] + 1} stopped: {c['error']}", file=sys.stderr)
    lost = [p for p in result.products if p["store_lost"]]
    for p in lost:
        print(f"recall fleet: product {p['product']} (cell {p['cell'] + 1}) stopped: the episode store was lost "
              f"during a retrieval: {p['store_lost']}", file=sys.stderr)
    unstored = [f["store_error"] for p in result.products for f in p["failures"] if f["store_error"]]
    for error in unstored:
        print(f"recall fleet: warning: a learned episode could not be stored: {error}", file=sys.stderr)
    check = _check(location)
    if args.plot:
        lone = run_fleet(FleetConfig(1, args.products, args.seed, kinds, args.operator,
                                     Path(tempfile.mkdtemp(prefix="recall-fleet-lone-")) / "episodes.sqlite",
                                     args.faults_per_product, problem, list(args.kb or [])), wiring, problem)
        plot(result, lone, args.plot)
    if args.json:
        print(json.dumps(data))
    else:
        print_report(data, where, before, check, args.plot)
    return exit_code(result)


def exit_code(result: Any) -> int:
    """The exit code of a fleet's run (a FleetResult), as EXIT_CODES says:
    the store lost before a cell lost, before a product not completed, before
    an episode not stored."""
    stopped = [c for c in result.cells if c["error"]]
    if any(p["store_lost"] for p in result.products) or any(c["store_lost"] for c in stopped):
        return exitcodes.STORE_LOST
    if any(c.get("cell_lost") for c in stopped):
        return exitcodes.CELL_LOST
    if sum(p["completed"] for p in result.products) != result.config.products or stopped:
        return exitcodes.FAILED
    unstored = any(f["store_error"] for p in result.products for f in p["failures"])
    return exitcodes.NOT_STORED if unstored else exitcodes.OK


def fleet_size(args: argparse.Namespace) -> int:
    """The number of cells: --cells, or one per --cell URL (both: they agree)."""
    urls = args.cell or []
    if not urls and args.cells is None:
        raise UsageError("give --cells N (simulated cells, one per process) or --cell URL once per remote cell")
    if urls and args.cells is not None and args.cells != len(urls):
        raise UsageError(f"--cells {args.cells} with {len(urls)} --cell URL(s): one URL per cell")
    if len(set(urls)) != len(urls):
        raise UsageError("--cell: each URL once (two supervisors cannot drive one cell)")
    return len(urls) or args.cells


def remote_cell_options(args: argparse.Namespace, url: str) -> argparse.Namespace:
    """What `remote_cell` reads, for one cell of the fleet (each cell's process connects anew)."""
    return argparse.Namespace(cell=url, cell_timeout=args.cell_timeout, cell_certificate=args.cell_certificate,
                              cell_private_key=args.cell_private_key,
                              cell_server_certificate=args.cell_server_certificate,
                              cell_password_file=args.cell_password_file, fault=None, render=None)


def check_remote_cells(args: argparse.Namespace) -> None:
    """Every --cell answers, is a recall cell and can be given each product's
    faults (a simulated one: `recall cell serve`): checked before any cell
    runs, the connection closed again (a forked process keeps no link of the parent's)."""
    from .cell_wiring import close_cell, remote_cell
    for url in args.cell or []:
        cell = remote_cell(remote_cell_options(args, url))
        try:
            if not cell.simulated:
                raise UsageError(f"--cell {url}: the cell has no Simulation object, so it cannot be given each "
                                 f"product's faults: a fleet needs simulated cells (recall cell serve)")
        finally:
            close_cell(cell)


def _check(location: Any) -> dict[str, Any] | None:
    """The store's integrity after the run (None when it cannot be read now)."""
    from recall.kb.episodes import EpisodeStore, StoreError, check_store
    try:
        with EpisodeStore(location, readonly=True) as store:
            return check_store(store)
    except StoreError as e:
        print(f"recall fleet: the store could not be checked after the run: {e}", file=sys.stderr)
        return None


def print_report(data: dict[str, Any], where: str, before: int, check: dict[str, Any] | None,
                 plot_file: str | None) -> None:
    rb = data["recovered_by"]
    print(f"fleet of {data['cells']} cells: {data['completed']}/{data['products']} products completed, "
          f"crashes: {data['crashes']}" + (f", no recovery exists: {data['no_recovery']}" if data["no_recovery"] else "") + (f", stopped by the store lost: {data['store_lost']}"
                                           if data["store_lost"] else ""))
    print(f"failures: {data['failures']} in {data['families']} families; interventions: {data['interventions']} "
          f"(by cell: {' '.join(map(str, data['interventions_by_cell']))}); waited for another cell's "
          f"demonstration: {data['waited_for_another_cell']}")
    print(f"recovered by episode {rb['episode']}, operator {rb['operator']}, planner {rb['planner']}, "
          f"search {rb['search']}; not recovered {rb['none']}")
    print(f"episodes stored: {data['episodes_stored']}, merged into stored ones: {data['merged']}")
    if check is not None:
        print(f"store {where}: {before} episodes before, {check['episodes']} after; "
              f"{'each exactly once' if check['unique'] else 'NOT unique: ' + json.dumps(check)}")
    print(f"wall {data['wall_seconds']:.1f} s; {data['products_per_hour']:.0f} products per hour"
          + (f"; plotted to {plot_file}" if plot_file else ""))


def plot(fleet: Any, lone: Any, path: str) -> None:
    """Interventions (cumulative) against products ended: the fleet, and one cell alone."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    from recall.sim.output import write_replacing
    fig, ax = plt.subplots(figsize=(7, 4))
    xs, ys = fleet.curve()
    ax.step(xs, ys, where="post", label=f"fleet of {fleet.config.cells} cells, one store")
    xs, ys = lone.curve()
    ax.step(xs, ys, where="post", linestyle="--", label="one cell alone, the same products")
    ax.set_xlabel("products ended")
    ax.set_ylabel("interventions (cumulative)")
    ax.set_title(f"{fleet.config.products} products, {len(fleet.families())} failure families")
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    fig.tight_layout()
    try:
        write_replacing(path, lambda tmp: fig.savefig(tmp, dpi=100))
    finally:
        plt.close(fig)
