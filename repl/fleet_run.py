"""A fleet: N supervisors as N processes, each with its own simulated cell,
sharing one episode store (`recall fleet`, bench/fleet.py).

The products are one sequence, drawn from the seed as `recall campaign
--seed S` draws them (plan, faults, and product k's cell seed S*100003+k),
and dealt round robin: cell c runs products c+1, c+1+N, ... So the fleet's
products do not depend on N, and one cell alone on the same seed runs
exactly the same products (the lone-cell curve of --plot).

Each cell process opens its own connection to the store; what one learns
is there for every other at its next retrieval, and a cell waiting for a
demonstration is told of it (kb.episodes.store_watch: the planner as
expert is looked past before and after it plans, not while). A product
whose retrieval could not read the store (past RECALL_STORE_TIMEOUT) is
stopped, `store_lost` saying why -- not a crash; the cell goes on with its
next product, the store perhaps back. A cell reports each
product as it ends (a queue); the parent gathers them in the order they
ended. The store each cell uses is timed (writes: learn, record_uses;
retrievals: matching, of_failed_op), and each learn says whether it stored
a new episode or merged into one (EpisodeStore.learn's "how") and which
episode it was told is stored; a cell on PostgreSQL reports too how often
its store found its connection gone (a server restarted reached it).

With --cell URL (one per cell), each cell's process connects to its own
remote simulated cell over OPC UA (kb/sim's OpcUaCell) and gives it each
product's faults and seed, as `recall campaign --cell` does; a cell lost
stops that cell's process (`cell_lost`), the others run on.

Processes are forked where the platform can (the parent's loaded kb is
shared, not loaded again per cell); the parent holds no store connection
when it forks.
"""
from __future__ import annotations

import multiprocessing
import random
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

WRITES = ("learn", "record_uses")
READS = ("matching", "of_failed_op")


class TimedStore:
    """An episode store whose writes and retrievals are timed, and whose
    learns are counted by how they merged. The id each learn returned is
    kept too (`stored`): the episodes this cell was told are in the store,
    which a check after the run (bench/fleet_restart.py) looks for there."""

    def __init__(self, store: Any) -> None:
        self.store = store
        self.seconds: dict[str, list[float]] = {"write": [], "read": []}
        self.learned: list[str | None] = []
        self.stored: list[tuple[int, str]] = []        # (id, the episode's text) of each learn

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self.store, name)
        if name not in WRITES and name not in READS:
            return attr
        kind = "write" if name in WRITES else "read"

        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = time.perf_counter()
            out = attr(*args, **kwargs)
            self.seconds[kind].append(time.perf_counter() - t0)
            if name == "learn":
                self.stored.append((out[0], _episode_text(*args[:4])))
                self.learned.append(out[1])
            return out
        return timed


def _episode_text(fop: Any, fdg: Any, skeleton: Any, details: Any) -> str:
    """A learned episode as the store writes it (store_check.check_learned reads it back)."""
    from recall.lang.terms import Struct
    from recall.lang.writer import Writer
    return Writer(True).text(Struct("episode", (fop, fdg, skeleton, details)))


@dataclass
class FleetConfig:
    cells: int
    products: int
    seed: int
    kinds: list[str]
    operator: str
    location: Any                # a path or a StoreURL
    faults_per_product: int = 1
    problem: str | None = None
    kb: list[str] = field(default_factory=list)
    timeout: float | None = None  # the store's (RECALL_STORE_TIMEOUT by default)
    remote: list[Any] = field(default_factory=list)   # per cell, remote_cell's options (--cell URL); [] simulated here


@dataclass
class FleetResult:
    config: FleetConfig
    products: list[dict[str, Any]]     # one per product run, in the order they ended
    cells: list[dict[str, Any]]        # one per cell: store timings, learns (how; id, text), error
    wall_seconds: float

    def families(self) -> set[tuple[str, str]]:
        return {(f["op"].split("(", 1)[0], f["diagnosis_class"]) for p in self.products for f in p["failures"]}

    def to_json(self) -> dict[str, Any]:
        """The report of `recall fleet --json`: these keys exactly."""
        ps = self.products
        n = self.config.cells
        by_cell = [0] * n
        for p in ps:
            by_cell[p["cell"]] += p["interventions"]
        recovered = {"episode": 0, "operator": 0, "planner": 0, "search": 0, "none": 0}
        for p in ps:
            for f in p["failures"]:
                recovered[f["recovered_by"]] = recovered.get(f["recovered_by"], 0) + 1
        learned = [how for c in self.cells for how in c["learned"]]
        completed = sum(p["completed"] for p in ps)
        return {"cells": n, "products": self.config.products, "completed": completed,
                "no_recovery": sum(bool(p.get("no_recovery")) for p in ps),
                "crashes": sum(p["crashed"] is not None for p in ps),
                "store_lost": sum(p["store_lost"] is not None for p in ps),
                "failures": sum(len(p["failures"]) for p in ps), "families": len(self.families()),
                "interventions": sum(by_cell), "interventions_by_cell": by_cell,
                "interventions_by_family": self.interventions_by_family(),
                "waited_for_another_cell": sum(f.get("waited_seconds", 0) > 0 for p in ps for f in p["failures"]),
                "recovered_by": recovered,
                "episodes_stored": sum(how is None for how in learned),
                "merged": sum(how is not None for how in learned),
                "wall_seconds": round(self.wall_seconds, 3),
                "products_per_hour": round(3600 * completed / self.wall_seconds, 1) if self.wall_seconds else 0.0}

    def interventions_by_family(self) -> dict[str, int]:
        """Demonstrations per family met ("op_class diagnosis_class"), 0 for a
        family recovered without one; "one demonstration per family per
        fleet" is every value at most 1."""
        counts: dict[str, int] = {}
        for p in self.products:
            for f in p["failures"]:
                key = f"{f['op'].split('(', 1)[0]} {f['diagnosis_class']}"
                counts[key] = counts.get(key, 0) + bool(f["demonstrated"])
        return dict(sorted(counts.items()))

    def curve(self) -> tuple[list[int], list[int]]:
        """(products ended, cumulative interventions), in the order products ended."""
        xs, ys, total = [], [], 0
        for i, p in enumerate(self.products, 1):
            total += p["interventions"]
            xs.append(i)
            ys.append(total)
        return xs, ys

    def latencies(self, kind: str) -> list[float]:
        return sorted(s for c in self.cells for s in c["seconds"][kind])


def _product_json(cell: int, run: Any, ended: float) -> dict[str, Any]:
    failures = run.result.failures if run.result else []
    return {"cell": cell, "product": run.index, "completed": run.completed, "crashed": run.crashed,
            "no_recovery": run.no_recovery,
            "store_lost": run.result.store_lost if run.result else None,
            "interventions": run.interventions, "ended": ended,
            "failures": [{"op": f.op, "diagnosis_class": f.diagnosis_class, "recovered_by": f.recovered_by,
                          "store_error": getattr(f, "store_error", None),
                          "demonstrated": f.demonstrated, "waited_seconds": f.waited_seconds} for f in failures]}


def _cell(cell: int, config: FleetConfig, wiring: Any, problem: str, queue: Any) -> None:
    """One cell's supervisor: its share of the products, on its own store connection."""
    timed = None
    error = None
    store_lost = cell_lost = False
    remote = None
    try:
        from recall.kb.episodes import EpisodeStore
        from recall.kb.supervision import SupervisedCampaign
        from recall.lang import writeq

        from .cell_wiring import UsageError, demonstrator_for, fired, plan_names, remote_cell

        if config.remote:
            try:
                remote = remote_cell(config.remote[cell])
            except UsageError:           # it answered the parent's check, not this process
                cell_lost = True
                raise

        def make_cell(specs: list[str], seed: int, plan: list[Any]) -> Any:
            faults = wiring.faults(specs, problem, plan_names([writeq(op) for op in plan]))
            if remote is not None:      # checked here against the plan, then given to the cell for its next Reset
                return remote.configure(specs, seed)
            return wiring.cell(faults, seed)

        with EpisodeStore(config.location, timeout=config.timeout) as store:
            timed = TimedStore(store)
            camp = SupervisedCampaign(make_cell, fired, wiring.engine, timed, demonstrator_for(config.operator, False),
                                      config.kinds, problem, faults_per_product=config.faults_per_product)
            rng = random.Random(config.seed)
            for k in range(1, config.products + 1):
                # every cell draws the whole sequence (as recall campaign does) and runs its share
                if config.faults_per_product == 1:
                    plan, spec = camp.draw(rng)
                    specs = [spec]
                else:
                    plan, specs = camp.draw_many(rng)
                if (k - 1) % config.cells != cell:
                    continue
                run = camp.product(k, plan, specs, config.seed * 100_003 + k)
                queue.put(("product", _product_json(cell, run, time.time())))
    except BaseException as exc:       # said to the parent, which reports the cell as stopped
        from recall.kb.episodes import StoreError
        from recall.sim.opcua.errors import CellLost
        error = exc.message() if isinstance(exc, CellLost) else f"{type(exc).__name__}: {exc}"
        store_lost = isinstance(exc, StoreError)
        cell_lost = cell_lost or isinstance(exc, CellLost)
        if not isinstance(exc, (KeyboardInterrupt, SystemExit, CellLost)) and not store_lost and not cell_lost:
            error += "\n" + traceback.format_exc(limit=4)
    finally:
        if remote is not None:
            remote.close()
    queue.put(("cell", {"cell": cell, "error": error, "store_lost": store_lost, "cell_lost": cell_lost,
                        "seconds": timed.seconds if timed else {"write": [], "read": []},
                        "learned": timed.learned if timed else [], "stored": timed.stored if timed else [],
                        "connections_lost": getattr(timed.store, "connections_lost", 0) if timed else 0}))


def run_fleet(config: FleetConfig, wiring: Any, problem: str, progress: Any = None) -> FleetResult:
    """Run the fleet; the products and cells as they reported."""
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    queue = ctx.Queue()
    t0 = time.perf_counter()
    procs = [ctx.Process(target=_cell, args=(c, config, wiring, problem, queue), daemon=True)
             for c in range(config.cells)]
    for p in procs:
        p.start()
    products: list[dict[str, Any]] = []
    cells: dict[int, dict[str, Any]] = {}
    try:
        while len(cells) < config.cells:
            try:
                kind, data = queue.get(timeout=1.0)
            except Exception:           # queue.Empty: a cell that died without a word is reported stopped
                for c, p in enumerate(procs):
                    if c not in cells and not p.is_alive() and p.exitcode not in (0, None):
                        cells[c] = {"cell": c, "error": f"the cell's process ended with exit code {p.exitcode}",
                                    "store_lost": False, "cell_lost": False, "seconds": {"write": [], "read": []},
                                    "learned": [], "stored": [], "connections_lost": 0}
                continue
            if kind == "product":
                products.append(data)
                if progress is not None:
                    progress(len(products), data)
            else:
                cells[data["cell"]] = data
    finally:
        for p in procs:
            p.join(timeout=5)
            if p.is_alive():
                p.terminate()
                p.join(timeout=5)
    return FleetResult(config, products, [cells[c] for c in sorted(cells)], time.perf_counter() - t0)
