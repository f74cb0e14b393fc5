"""A fleet of 1, 2 and 4 cells on SQLite and on PostgreSQL, the same seed
and products each time: products per hour, interventions, and the store's
write (learn, record_uses) and retrieval (matching, of_failed_op) latency,
median and p99, as each cell's process measured them.

    python bench/fleet.py [--products M] [--seed S | --seeds 1,2,3] [--cells 1,2,4]
                          [--pg postgresql://user@host:port/db]

Per run also: products no recovery exists for (the planner proved it: they
cannot be completed by anyone), failures whose cell waited for another's
demonstration of the family, and the interventions against the issue's
bound (families + cells - 1: one early meeting per other cell).

--pg (or $RECALL_BENCH_PG) names a server where the bench may create
databases (one fresh database per run, dropped afterwards); without it the
PostgreSQL rows are left out. Every run starts from an empty store. The
figures are wall-clock on whatever else the machine is doing: read them
beside the load average printed first.
"""
from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import uuid
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit


def pct(xs: list[float], q: float) -> float | None:
    if not xs:
        return None
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def ms(x: float | None) -> str:
    return "-" if x is None else f"{1000 * x:.2f}"


def fresh_pg(admin: str) -> tuple[str, str]:
    import psycopg
    name = "bench_" + uuid.uuid4().hex[:12]
    with psycopg.connect(admin, autocommit=True) as c:
        c.execute(f'CREATE DATABASE "{name}"')
    return urlunsplit(urlsplit(admin)._replace(path="/" + name)), name


def drop_pg(admin: str, name: str) -> None:
    import psycopg
    with psycopg.connect(admin, autocommit=True) as c:
        c.execute(f'DROP DATABASE IF EXISTS "{name}"')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--products", type=int, default=16)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--seeds", help="comma-separated seeds, each run in every configuration (instead of --seed)")
    ap.add_argument("--cells", default="1,2,4")
    ap.add_argument("--pg", default=os.environ.get("RECALL_BENCH_PG"))
    args = ap.parse_args()

    from recall.kb.episodes import StoreURL, check_store
    from recall.kb.episodes.store import EpisodeStore
    from recall.kb.supervision import parse_kinds
    from recall.repl.cell_wiring import CellWiring
    from recall.repl.fleet_run import FleetConfig, run_fleet

    wiring = CellWiring([])
    problem = wiring.problem(None)
    kinds = parse_kinds("defective,slip,collision")
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; {os.cpu_count()} cores; "
          f"{args.products} products")
    seeds = [int(x) for x in args.seeds.split(",")] if args.seeds else [args.seed]
    backends = ["sqlite"] + (["postgresql"] if args.pg else [])
    if not args.pg:
        print("(no --pg / $RECALL_BENCH_PG: PostgreSQL left out)")
    head = ("store", "seed", "cells", "done", "no rec", "prod/h", "interv", "bound", "waited", "families",
            "episodes", "unique",
            "write ms med", "p99", "read ms med", "p99", "wall s")
    rows = [head]
    pph: dict[tuple[str, int, int], float] = {}
    walls: dict[tuple[str, int, int], float] = {}
    within = []
    runs = [(b, seed, int(c)) for b in backends for seed in seeds for c in args.cells.split(",")]
    for backend, seed, n in runs:
        dropped = None
        if backend == "sqlite":
            location = Path(tempfile.mkdtemp(prefix="recall-bench-fleet-")) / "episodes.sqlite"
        else:
            url, dropped = fresh_pg(args.pg)
            location = StoreURL(url)
        try:
            EpisodeStore(location).close()
            result = run_fleet(FleetConfig(n, args.products, seed, kinds, "planner", location), wiring,
                               problem)
            with EpisodeStore(location, readonly=True) as s:
                check = check_store(s)
        finally:
            if dropped:
                drop_pg(args.pg, dropped)
        data = result.to_json()
        w, r = result.latencies("write"), result.latencies("read")
        pph[backend, seed, n] = data["products_per_hour"]
        walls[backend, seed, n] = data["wall_seconds"]
        bound = data["families"] + n - 1
        within.append(data["interventions"] <= bound)
        rows.append((backend, str(seed), str(n), f"{data['completed']}/{data['products']}", str(data["no_recovery"]),
                     f"{data['products_per_hour']:.0f}", str(data["interventions"]), str(bound),
                     str(data["waited_for_another_cell"]), str(data["families"]), str(check["episodes"]),
                     "yes" if check["unique"] else "NO", ms(statistics.median(w) if w else None), ms(pct(w, .99)),
                     ms(statistics.median(r) if r else None), ms(pct(r, .99)), f"{data['wall_seconds']:.1f}"))
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    for row in rows:
        print("  ".join(c.rjust(wd) for c, wd in zip(row, widths)))
    for backend in backends:
        for seed in seeds:
            if (backend, seed, 1) in pph and (backend, seed, 2) in pph and pph[backend, seed, 1]:
                print(f"{backend}, seed {seed}: 2 cells / 1 cell products per hour = "
                      f"{pph[backend, seed, 2] / pph[backend, seed, 1]:.2f}x")
    for seed in seeds:
        for n in sorted({n for _, s, n in walls if s == seed}):
            if ("sqlite", seed, n) in walls and ("postgresql", seed, n) in walls:
                print(f"seed {seed}, {n} cell(s): PostgreSQL wall / SQLite wall = "
                      f"{walls['postgresql', seed, n] / walls['sqlite', seed, n]:.3f}")
    print(f"interventions within families + cells - 1: {sum(within)} of {len(within)} runs")

if __name__ == "__main__":
    main()
