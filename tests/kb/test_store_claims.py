"""Claims on a failure family's demonstration (kb.episodes.store_claims):
held by one store at a time on SQLite and PostgreSQL, re-entrant, given
back by release, and dropped with the holder (its store closed, its
process ended) -- so a fleet asks once per family and never stays stuck."""
from __future__ import annotations

import subprocess
import sys

import pytest
from pg_server import pg_url_or_skip

from recall.kb.episodes.store import EpisodeStore
from recall.lang import read_term

FOP, FDG = read_term("assemble(r, g, o, s, p, a, f)")[0], read_term("defective_part(o)")[0]
OTHER = read_term("jammed(x)")[0]


@pytest.fixture(params=["sqlite", "postgresql"])
def location(request, tmp_path):
    if request.param == "sqlite":
        return str(tmp_path / "claims.sqlite")
    from pg_server import fresh_database
    return fresh_database(pg_url_or_skip())


def test_a_claim_is_held_by_one_store_at_a_time_and_given_back(location):
    with EpisodeStore(location) as a, EpisodeStore(location) as b:
        assert a.claim(FOP, FDG)
        assert not b.claim(FOP, FDG)                 # another supervisor is demonstrating the family
        assert b.claim(FOP, OTHER)                   # another family is free
        assert a.claim(FOP, FDG)                     # re-entrant: a recovery's own failure of the family
        a.release(FOP, FDG)
        assert not b.claim(FOP, FDG)                 # still held once
        a.release(FOP, FDG)
        assert b.claim(FOP, FDG) and not a.claim(FOP, FDG)
        a.release(FOP, FDG)                          # a release of what is not held changes nothing
        assert not a.claim(FOP, FDG)


def test_a_closed_store_holds_no_claim(location):
    a = EpisodeStore(location)
    assert a.claim(FOP, FDG)
    a.close()
    with EpisodeStore(location) as b:
        assert b.claim(FOP, FDG)


def test_a_claim_goes_with_the_process_that_held_it(location):
    code = ("import sys, os; from recall.kb.episodes.store import EpisodeStore; from recall.lang import read_term\n"
            "s = EpisodeStore(sys.argv[1]); assert s.claim(read_term(sys.argv[2])[0], read_term(sys.argv[3])[0])\n"
            "print('held', flush=True); os._exit(0)")      # no release, no close: the process just ends
    r = subprocess.run([sys.executable, "-c", code, location, "assemble(r, g, o, s, p, a, f)", "defective_part(o)"],
                       capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "held", r.stderr
    with EpisodeStore(location) as b:
        assert b.claim(FOP, FDG)


def test_a_store_opened_for_reading_claims_nothing_and_grants_every_claim(tmp_path):
    path = tmp_path / "claims.sqlite"
    EpisodeStore(path).close()
    with EpisodeStore(path) as a, EpisodeStore(path, readonly=True) as reader:
        assert a.claim(FOP, FDG)
        assert reader.claim(FOP, FDG)                # it learns nothing: nobody waits for it, nor it for them
