"""The store lost during a retrieval (issue 26): the run stops there with
`store_lost` -- `recall supervise` exit 8, a fleet's product stopped, not
crashed -- instead of a StoreError escaping the supervisor."""
from __future__ import annotations

from pathlib import Path

import pytest
from pg_server import Cluster, binaries
from supervisor_support import cell, wiring

from recall.kb.episodes.store import EpisodeStore, StoreError
from recall.kb.supervision.demonstrators import PlannerDemonstrator
from recall.kb.supervision.supervisor import Supervisor
from recall.repl import exitcodes
from recall.repl.cmd_supervise import exit_code

FAULT = "jam:feeder_sp"
DATA = Path(__file__).resolve().parents[1] / "data"


def test_a_store_that_cannot_be_read_for_the_retrieval_stops_the_run(tmp_path, monkeypatch):
    def lost(self, *a, **k):
        raise StoreError(f"{self.path}: the episode store is locked by pid 1; gave up after 0 s")
    monkeypatch.setattr(EpisodeStore, "matching", lost)
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        result = Supervisor(cell([FAULT]), engine=wiring().engine, store=store,
                            demonstrator=PlannerDemonstrator()).run()
    (f,) = result.failures
    assert f.recovered_by == "none" and not f.demonstrated            # nobody asked: the run stops
    assert "locked by pid 1" in result.store_lost and result.stopped.startswith("the episode store was lost")
    assert result.to_json()["store_lost"] == result.store_lost
    assert exit_code(result) == exitcodes.STORE_LOST == 8


def test_a_server_stopped_before_the_retrieval_is_the_store_lost(tmp_path):
    bindir = binaries()
    if bindir is None:
        pytest.skip("no PostgreSQL server binary (initdb, pg_ctl) on this machine")
    cluster = Cluster(bindir)
    try:
        url = cluster.start()
        with EpisodeStore(url, timeout=1) as store:
            cluster.pg_ctl("stop", "-m", "fast", "-w")
            result = Supervisor(cell([FAULT]), engine=wiring().engine, store=store,
                                demonstrator=PlannerDemonstrator()).run()
    finally:
        cluster.stop()
    assert not result.completed and result.failures[0].recovered_by == "none"
    assert "not regained in 1 s" in result.store_lost and exit_code(result) == 8


def test_a_store_lost_in_a_nested_retrieval_stops_the_product_and_gives_nothing_up(tmp_path, monkeypatch):
    """A lock pin slips and comes to rest where the fingers cannot take it
    (tests/kb/test_supervisor_campaign_stops.py): its nested pick-up failure
    would have the pin given up for a spare; the store lost at that
    failure's retrieval stops the product instead."""
    from recall.repl.cmd_supervise import read_plan
    plan = read_plan(str(DATA / "cranfield_pins_last.plan"))
    real, calls = EpisodeStore.matching, []

    def second_lost(self, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise StoreError(f"{self.path}: the connection was lost and not regained in 1 s")
        return real(self, *a, **k)
    monkeypatch.setattr(EpisodeStore, "matching", second_lost)
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        result = Supervisor(cell(["slip:op=22,at=0.33"], 100020, plan), engine=wiring().engine, store=store,
                            demonstrator=PlannerDemonstrator()).run(plan)
    assert not result.completed and "not regained" in result.store_lost and exit_code(result) == 8
    assert [f.depth for f in result.failures] == [0, 1] and not any(f.given_up for f in result.failures)
