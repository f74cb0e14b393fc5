"""Fixtures shared by the test packages."""
from __future__ import annotations

import pytest

from tests.kb.pg_server import Cluster, binaries


@pytest.fixture
def own_cluster():
    """A cluster this test may restart (not the shared one)."""
    bindir = binaries()
    if bindir is None:
        pytest.skip("no PostgreSQL server binary (initdb, pg_ctl) on this machine")
    cluster = Cluster(bindir)
    url = cluster.start()
    yield cluster, url
    cluster.stop()
