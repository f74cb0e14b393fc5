"""Faults are drawn among the resources a problem uses (kb.diagnosis.campaign.ProblemScope)."""
from __future__ import annotations

from recall.kb.diagnosis.campaign import ProblemScope


def test_cranfields_scope(engine):
    sc = ProblemScope.of(engine, "cranfield")
    assert (sc.product, sc.fixture) == ("cranfield", "fix_1")
    assert sc.tools == {"gp_1", "gp_2", "gp_3"}
    assert sc.feeders == {"feeder_sp", "feeder_cb"}
    assert sc.pallets == {"pal_1", "pal_2"}


def test_a_small_products_scope_leaves_out_what_it_does_not_use(small_engine):
    sc = ProblemScope.of(small_engine, "tiny1")
    assert (sc.product, sc.tools, sc.feeders, sc.pallets) == ("tiny1", {"gp_1", "gp_3"}, {"feeder_sp"}, {"pal_2"})
