"""A fleet on PostgreSQL whose server is restarted in the middle of the
run (issue 26's fault-tolerance target), checked afterwards: every cell
retried with back-off and went on, or stopped its product with store_lost
(exit 8); no crash; every episode a cell was told is stored is there once;
every stored episode reads back whole.

    python bench/fleet_restart.py [--cells N] [--products M] [--seeds 1,2]
                                  [--at 0.3,0.6] [--down D] [--timeout T]

For each seed the fleet runs first without a restart (the baseline), then
once per fraction of --at: the server is restarted when that fraction of
the baseline's wall time has passed (`pg_ctl restart -m fast`; with --down
D, stopped fast, left down D seconds, then started). Every run starts from
an empty database. The bench makes its own throw-away cluster (initdb in a
temporary directory, tests/kb/pg_server.py): it must own the server to
restart it, so it takes no --pg of a server someone else runs (which is
also why it is not an option of bench/fleet.py: that bench measures
throughput on a server it may only create databases on, this one the
store's behaviour under a fault, against a baseline of its own). --timeout
is the cells' RECALL_STORE_TIMEOUT (default the store's, 10 s): a --down
longer than it should stop products with store_lost, not crash them.

Per run: products completed, crashes, products stopped with store_lost,
learns refused (store_error), the exit code `recall fleet` would give
(cmd_fleet.exit_code), the learns that returned an id (from each cell's
TimedStore) against the episodes in the store afterwards (present as they
are, or covered by the merge of a later learn; lost), the store's
uniqueness check (store_check.check_store), the episodes not whole, the
learns the records count beyond those that returned (a COMMIT lost in
flight and retried counts twice), interventions and wall time against the
baseline's. Wall-clock figures depend on the machine's load: it is printed.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import threading
import time
import uuid
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def pg_server() -> Any:
    """tests/kb/pg_server.py: the throw-away cluster the tests use."""
    spec = importlib.util.spec_from_file_location("pg_server", ROOT / "tests" / "kb" / "pg_server.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


class Restarter:
    """Restarts the cluster `after` seconds from start() in a thread; says
    when the restart began and ended, relative to start()."""

    def __init__(self, cluster: Any, after: float, down: float) -> None:
        self.cluster, self.after, self.down = cluster, after, down
        self.began: float | None = None
        self.ended: float | None = None
        self.error: str | None = None
        self.t0 = 0.0
        self.thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> None:
        self.t0 = time.perf_counter()
        self.thread.start()

    def _run(self) -> None:
        time.sleep(self.after)
        self.began = time.perf_counter() - self.t0
        try:
            if self.down > 0:
                self.cluster.pg_ctl("stop", "-m", "fast", "-w")
                time.sleep(self.down)
                self.cluster.pg_ctl("start", "-w", "-l", str(self.cluster.dir / "log"))
            else:
                self.cluster.restart()
        except Exception as exc:       # reported in the figures, not raised in a thread
            self.error = f"{type(exc).__name__}: {exc}"
        self.ended = time.perf_counter() - self.t0


def fresh_database(admin: str) -> str:
    from urllib.parse import urlsplit, urlunsplit

    import psycopg
    name = "restart_" + uuid.uuid4().hex[:12]
    with psycopg.connect(admin, autocommit=True) as c:
        c.execute(f'CREATE DATABASE "{name}"')
    return urlunsplit(urlsplit(admin)._replace(path="/" + name))


def run_once(cluster: Any, admin: str, cells: int, products: int, seed: int, timeout: float | None,
             restart_after: float | None, down: float) -> dict[str, Any]:
    """One fleet on a fresh database, the server restarted `restart_after`
    seconds in (None: not restarted); its figures, computed."""
    from recall.kb.episodes import StoreURL, check_store
    from recall.kb.episodes.store import EpisodeStore
    from recall.kb.episodes.store_check import check_learned
    from recall.kb.supervision import parse_kinds
    from recall.repl.cell_wiring import CellWiring
    from recall.repl.cmd_fleet import exit_code
    from recall.repl.fleet_run import FleetConfig, run_fleet

    wiring = CellWiring([])
    problem = wiring.problem(None)
    location = StoreURL(fresh_database(admin))
    EpisodeStore(location).close()                 # made a store before the cells start, as recall fleet does
    config = FleetConfig(cells, products, seed, parse_kinds("defective,slip,collision"), "planner", location,
                         problem=problem, timeout=timeout)
    restarter = None if restart_after is None else Restarter(cluster, restart_after, down)
    if restarter:
        restarter.start()
    result = run_fleet(config, wiring, problem)
    if restarter:
        restarter.thread.join()
    with EpisodeStore(location, readonly=True) as store:
        unique = check_store(store)
        learned = check_learned(store, [tuple(x) for c in result.cells for x in c["stored"]])
    data = result.to_json()
    return {"data": data, "exit": exit_code(result), "unique": unique, "learned": learned,
            "connections_lost": sum(c.get("connections_lost", 0) for c in result.cells),
            "refused": sum(bool(f["store_error"]) for p in result.products for f in p["failures"]),
            "cells_stopped": [c["error"].splitlines()[0] for c in result.cells if c["error"]],
            "crashed": [p["crashed"].splitlines()[0] for p in result.products if p["crashed"]],
            "restart": None if restarter is None else (restarter.began, restarter.ended, restarter.error),
            "inside": restarter is None or (restarter.ended is not None and restarter.ended < data["wall_seconds"])}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cells", type=int, default=4)
    ap.add_argument("--products", type=int, default=40)
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--at", default="0.3,0.6", help="restart times, as fractions of the baseline's wall time")
    ap.add_argument("--down", type=float, default=0.0, help="seconds the server stays stopped (0: a fast restart)")
    ap.add_argument("--timeout", type=float, default=None, help="the cells' store timeout (RECALL_STORE_TIMEOUT)")
    args = ap.parse_args()

    pg = pg_server()
    bindir = pg.binaries()
    if bindir is None:
        raise SystemExit("fleet_restart: no PostgreSQL server binary (initdb, pg_ctl) on this machine")
    cluster = pg.Cluster(bindir)
    admin = cluster.start()
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; {os.cpu_count()} cores; "
          f"{args.cells} cells, {args.products} products; restart: "
          f"{'stop ' + format(args.down, 'g') + ' s, start' if args.down else 'pg_ctl restart -m fast'}; "
          f"store timeout {args.timeout if args.timeout is not None else 'default'}")
    head = ("seed", "restart at s", "conn lost", "done", "crash", "lost", "refused", "exit", "told", "present", "covered",
            "LOST", "episodes", "unique", "not whole", "doubled", "interv", "wall s", "wall/base", "interv-base")
    rows = [head]
    problems: list[str] = []
    try:
        for seed in (int(s) for s in args.seeds.split(",")):
            base = run_once(cluster, admin, args.cells, args.products, seed, args.timeout, None, 0)
            runs = [("-", base)]
            for frac in (float(f) for f in args.at.split(",")):
                after = frac * base["data"]["wall_seconds"]
                runs.append((f"{after:.1f}", run_once(cluster, admin, args.cells, args.products, seed, args.timeout,
                                                     after, args.down)))
            for at, r in runs:
                d, lc = r["data"], r["learned"]
                if r["restart"]:
                    began, ended, error = r["restart"]
                    at = f"{began:.1f}-{ended:.1f}" if ended is not None else at
                    if error or not r["inside"]:
                        problems.append(f"seed {seed}, restart {at}: " + (error or "the restart ended after the run"))
                problems += [f"seed {seed}, restart {at}: cell stopped: {e}" for e in r["cells_stopped"]]
                problems += [f"seed {seed}, restart {at}: crash: {e}" for e in r["crashed"]]
                rows.append((str(seed), at, str(r["connections_lost"]), f"{d['completed']}/{d['products']}", str(d["crashes"]), str(d["store_lost"]),
                             str(r["refused"]), str(r["exit"]), str(lc["told_stored"]), str(lc["present"]),
                             str(lc["covered"]), str(len(lc["lost"])), str(lc["episodes"]),
                             "yes" if r["unique"]["unique"] else "NO",
                             str(len(lc["not_whole"]) + lc["unreadable"]), str(lc["doubled"]),
                             str(d["interventions"]), f"{d['wall_seconds']:.1f}",
                             f"{d['wall_seconds'] / base['data']['wall_seconds']:.2f}",
                             f"{d['interventions'] - base['data']['interventions']:+d}"))
    finally:
        cluster.stop()
    widths = [max(len(row[i]) for row in rows) for i in range(len(head))]
    for row in rows:
        print("  ".join(c.rjust(w) for c, w in zip(row, widths)))
    print("conn lost: statements that found their connection gone (summed over the cells); "
          "told: learns that returned an id; present: those ids in the store afterwards; covered: absent, "
          "but a stored episode of the family covers it (a later merge); LOST: neither; doubled: learns the "
          "records count beyond those that returned")
    for p in problems:
        print("  " + p)


if __name__ == "__main__":
    main()
