"""A fleet on PostgreSQL whose server goes away in the middle of the run
(issue 26's fault-tolerance target): restarted fast, every cell reconnects
and goes on -- every product completed, no crash, no learn refused;
stopped for longer than the cells' store timeout, the products that needed
the store then stop with store_lost (exit 8), none crashes. Either way
every episode a cell was told is stored is there exactly once, and every
stored episode reads back whole (store_check.check_learned).

The server is stopped or restarted from a thread when the first product
report reaches the parent (run_fleet's `progress`), so it falls inside the
run: the other products are still to come."""
from __future__ import annotations

import threading
import time

import pytest

from recall.kb.episodes import StoreURL, check_store
from recall.kb.episodes.store import EpisodeStore
from recall.kb.episodes.store_check import check_learned
from recall.kb.supervision import parse_kinds
from recall.repl import exitcodes
from recall.repl.cell_wiring import CellWiring
from recall.repl.cmd_fleet import exit_code
from recall.repl.fleet_run import FleetConfig, run_fleet
from tests.kb.pg_server import Cluster, with_database

CELLS, PRODUCTS, SEED = 2, 6, 1


@pytest.fixture(scope="module")
def wiring():
    w = CellWiring([])
    return w, w.problem(None)


def fleet_with_the_server_away(cluster, admin, wiring, timeout, away, back_inside=True):
    """The fleet on a fresh database of `cluster`; `away(cluster)` run in a
    thread when the first product has ended (and, `back_inside`, over
    before the run ended). (result, check_store's report, check_learned's)."""
    import psycopg
    with psycopg.connect(admin, autocommit=True) as c:
        c.execute("CREATE DATABASE fleet")
    location = StoreURL(with_database(admin, "fleet"))
    EpisodeStore(location).close()
    w, problem = wiring
    outcome: dict[str, object] = {}

    def act():
        outcome["began"] = time.perf_counter()
        try:
            away(cluster)
        except Exception as exc:        # said to the test, not lost in the thread
            outcome["error"] = exc
        outcome["ended"] = time.perf_counter()
    thread = threading.Thread(target=act, daemon=True)

    def progress(n, product):
        if n == 1:
            thread.start()
    config = FleetConfig(CELLS, PRODUCTS, SEED, parse_kinds("defective,slip,collision"), "planner", location,
                         problem=problem, timeout=timeout)
    t0 = time.perf_counter()
    result = run_fleet(config, w, problem, progress)
    outcome["run_ended"] = time.perf_counter()
    thread.join(timeout=120)
    assert "error" not in outcome, outcome
    assert t0 < outcome["began"] < outcome["run_ended"]             # the server went away inside the run
    assert not back_inside or outcome["ended"] < outcome["run_ended"]
    with EpisodeStore(location, readonly=True) as store:
        unique = check_store(store)
        learned = check_learned(store, [tuple(x) for c in result.cells for x in c["stored"]])
    return result, unique, learned


def assert_nothing_lost_or_half_written(result, unique, learned):
    assert not [c["error"] for c in result.cells if c["error"]]
    assert [p["crashed"] for p in result.products if p["crashed"]] == []
    assert learned["told_stored"] >= 1
    assert learned["lost"] == [] and learned["not_whole"] == [] and learned["unreadable"] == 0, learned
    assert learned["ok"] and unique["unique"], (learned, unique)


def test_a_server_restarted_fast_mid_run_is_reconnected_to_and_every_product_completes(own_cluster, wiring):
    cluster, admin = own_cluster
    result, unique, learned = fleet_with_the_server_away(cluster, admin, wiring, 30, Cluster.restart)
    data = result.to_json()
    assert_nothing_lost_or_half_written(result, unique, learned)
    assert (data["completed"], data["crashes"], data["store_lost"]) == (PRODUCTS, 0, 0), result.products
    assert not [f["store_error"] for p in result.products for f in p["failures"] if f["store_error"]]
    assert exit_code(result) == exitcodes.OK
    assert learned["untold"] == [] and learned["doubled"] == 0, learned
    assert sum(c["connections_lost"] for c in result.cells) >= 1        # the restart reached a cell


def test_a_server_away_past_the_timeout_stops_products_with_store_lost_never_a_crash(own_cluster, wiring):
    def away(cluster):
        cluster.pg_ctl("stop", "-m", "fast", "-w")
        time.sleep(6)
        cluster.pg_ctl("start", "-w", "-l", str(cluster.dir / "log"))
    cluster, admin = own_cluster
    result, unique, learned = fleet_with_the_server_away(cluster, admin, wiring, 1, away, back_inside=False)
    data = result.to_json()
    assert_nothing_lost_or_half_written(result, unique, learned)
    assert data["crashes"] == 0 and data["store_lost"] >= 1
    assert all(p["completed"] or p["store_lost"] for p in result.products), result.products
    assert exit_code(result) == exitcodes.STORE_LOST
