"""`recall fleet` (N supervisor processes on one store) and the store's
command-line side: postgresql:// URLs for --store, `recall episodes migrate`
and `copy`, and every refusal of a bad store exit 2 with a clear message,
nothing changed and no password shown."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from recall.kb.episodes import check_store
from recall.kb.episodes.store import EpisodeStore
from recall.lang import read_term
from tests.kb.pg_server import pg_url_or_skip, without_password

ROOT = Path(__file__).parents[2]
EPISODE = "e(f(X, Y), d(X), [[pick(Y), []]], details([], [], []))"


def recall(*args, env=None):
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          timeout=900, cwd=ROOT, env={**os.environ, **(env or {})})


@pytest.fixture
def pg_url():
    return pg_url_or_skip()


def secret_of(url: str) -> str:
    return without_password(url)[1]


# -- the store on the command line ------------------------------------------------------------

def test_copy_migrate_and_list_work_on_a_postgresql_url_shown_without_its_password(tmp_path, pg_url):
    src = tmp_path / "s.sqlite"
    with EpisodeStore(src) as s:
        s.learn(*read_term(EPISODE)[0].args)
    r = recall("episodes", "copy", str(src), pg_url, "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert (out["read"], out["new"], out["merged"]) == (1, 1, 0)
    assert secret_of(pg_url) not in r.stdout + r.stderr and ":***@" in out["destination"]
    r = recall("episodes", "migrate", "--store", pg_url, "--json")
    assert r.returncode == 0 and json.loads(r.stdout) == {"store": out["destination"], "from": 2, "to": 2,
                                                         "migrated": False}
    bare, password = without_password(pg_url)
    r = recall("episodes", "list", "--json", env={"RECALL_STORE": bare, "PGPASSWORD": password})
    assert r.returncode == 0, r.stderr
    assert [e["failed_operation"] for e in json.loads(r.stdout)] == ["f(A,B)"]


def test_a_pgpass_file_gives_the_password(tmp_path, pg_url):
    from urllib.parse import urlsplit
    bare, password = without_password(pg_url)
    u = urlsplit(pg_url)
    passfile = tmp_path / "pgpass"
    passfile.write_text(f"{u.hostname}:{u.port}:*:{u.username}:{password}\n")
    passfile.chmod(0o600)
    EpisodeStore(pg_url).close()
    env = {"PGPASSFILE": str(passfile), "PGPASSWORD": ""}
    r = recall("episodes", "migrate", "--store", bare, env=env)
    assert r.returncode == 0, r.stderr
    passfile.write_text(f"{u.hostname}:{u.port}:*:{u.username}:not-it\n")
    r = recall("episodes", "migrate", "--store", bare, env=env)
    assert r.returncode == 2 and "authentication failed" in r.stderr


def test_migrate_says_when_a_sqlite_store_was_migrated(tmp_path):
    import shutil
    path = tmp_path / "k3.sqlite"
    shutil.copy(ROOT / "tests" / "data" / "episodes_campaign_k3_seed3.sqlite", path)
    r = recall("episodes", "migrate", "--store", str(path), "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["from"] == 1 and json.loads(r.stdout)["to"] == 2
    r = recall("episodes", "migrate", "--store", str(path), "--json")
    assert json.loads(r.stdout)["migrated"] is False
    r = recall("episodes", "migrate", "--store", str(tmp_path / "none.sqlite"))
    assert r.returncode == 2 and "no episode store there" in r.stderr and not (tmp_path / "none.sqlite").exists()


def bad_stores(pg_url: str) -> dict[str, tuple[str, str]]:
    """name -> (URL, what the message says)."""
    import psycopg
    with psycopg.connect(pg_url, autocommit=True) as c:
        c.execute("CREATE TABLE payroll (n INTEGER)")
    from tests.kb.pg_server import fresh_database, with_database
    newer = fresh_database(with_database(pg_url, "postgres"))
    with EpisodeStore(newer) as s:
        s.conn.execute("UPDATE recall_store SET value = '9' WHERE name = 'schema_version'")
    return {"wrong password": (pg_url.replace(f":{secret_of(pg_url)}@", ":N0tThePassword@"), "authentication failed"),
            "unreachable": ("postgresql://recall:Hunter2Secret@127.0.0.1:1/x", "unreachable"),
            "not a store": (pg_url, "not an episode store"),
            "newer": (newer, "schema version 9, newer")}


@pytest.mark.parametrize("command", [["episodes", "list"], ["episodes", "migrate"],
                                     ["fleet", "--cells", "2", "--products", "2"]])
def test_a_bad_server_store_is_exit_2_with_its_reason_nothing_changed_no_password(pg_url, command):
    import psycopg
    for name, (url, said) in bad_stores(pg_url).items():
        r = recall(*command, "--store", url)
        assert r.returncode == 2, (name, r.stderr)
        assert said in r.stderr, (name, r.stderr)
        assert "Traceback" not in r.stderr
        for secret in ("N0tThePassword", "Hunter2Secret", secret_of(pg_url)):
            assert secret not in r.stdout + r.stderr, name
    with psycopg.connect(pg_url) as c:
        assert {r[0] for r in c.execute("SELECT table_name FROM information_schema.tables "
                                        "WHERE table_schema = 'public'")} == {"payroll"}


def test_a_malformed_url_is_exit_2():
    r = recall("episodes", "list", "--store", "postgresql://u:pw@h:notaport/db")
    assert r.returncode == 2 and "port is not a number" in r.stderr and "pw" not in r.stderr.replace("postgresql", "")


def test_without_psycopg_a_url_is_exit_2_naming_the_extra(tmp_path):
    code = ("import sys; sys.modules['psycopg'] = None; from recall.repl.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    for args in (["fleet", "--cells", "1", "--products", "1", "--store", "postgresql://u@127.0.0.1:1/db"],
                 ["episodes", "list", "--store", "postgresql://u@127.0.0.1:1/db"]):
        r = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, cwd=ROOT,
                           timeout=300)
        assert r.returncode == 2 and "pip install 'recall[fleet]'" in r.stderr, r.stderr


# -- the fleet ---------------------------------------------------------------------------------

EXPECTED_KEYS = {"cells", "products", "completed", "no_recovery", "crashes", "store_lost", "failures", "families",
                 "interventions", "interventions_by_cell", "interventions_by_family", "waited_for_another_cell",
                 "recovered_by", "episodes_stored", "merged", "wall_seconds", "products_per_hour"}


@pytest.fixture(scope="module")
def fleet_on_postgresql():
    url = pg_url_or_skip()
    r = recall("fleet", "--cells", "3", "--products", "9", "--seed", "1", "--store", url, "--json")
    return url, r


def test_a_fleet_on_postgresql_completes_shares_its_episodes_and_stores_each_once(fleet_on_postgresql):
    url, r = fleet_on_postgresql
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert set(data) == EXPECTED_KEYS
    assert (data["cells"], data["products"], data["completed"], data["crashes"]) == (3, 9, 9, 0)
    assert len(data["interventions_by_cell"]) == 3 and sum(data["interventions_by_cell"]) == data["interventions"]
    assert data["interventions"] <= data["families"] + 2          # at most one early meeting per other cell
    assert sum(data["interventions_by_family"].values()) == data["interventions"]
    assert len(data["interventions_by_family"]) == data["families"] and data["no_recovery"] == 0
    assert data["recovered_by"]["episode"] >= 1                   # a cell recovered from what another learned
    assert secret_of(url) not in r.stdout + r.stderr
    with EpisodeStore(url, readonly=True) as s:
        report = check_store(s)
    assert report["unique"] and report["episodes"] == data["episodes_stored"]
    assert report["learned"] == data["episodes_stored"] + data["merged"]


def test_the_fleet_runs_the_products_of_a_campaign_of_the_same_seed(tmp_path):
    """One cell of a fleet on SQLite meets the same failures as recall campaign on the same seed."""
    r = recall("fleet", "--cells", "1", "--products", "3", "--seed", "2", "--store", str(tmp_path / "f.sqlite"),
               "--json")
    c = recall("campaign", "--products", "3", "--seed", "2", "--store", str(tmp_path / "c.sqlite"), "--json")
    assert r.returncode == 0 and c.returncode == 0, r.stderr + c.stderr
    fleet, camp = json.loads(r.stdout), json.loads(c.stdout)
    assert fleet["failures"] == camp["failures"] and fleet["families"] == camp["families"]
    assert fleet["interventions"] == sum(camp["interventions_by_product"])
    assert fleet["recovered_by"] == camp["recovered_by"]


def test_a_fleet_on_sqlite_plots_the_fleet_beside_one_cell_alone(tmp_path):
    png = tmp_path / "curve.png"
    r = recall("fleet", "--cells", "2", "--products", "4", "--seed", "1", "--store", str(tmp_path / "f.sqlite"),
               "--plot", str(png))
    assert r.returncode == 0, r.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "4/4 products completed" in r.stdout and "each exactly once" in r.stdout


@pytest.mark.parametrize("args, said", [
    (["--cells", "0", "--products", "2"], "must be at least 1"),
    (["--cells", "2", "--products", "2", "--operator", "ask"], "`recall supervise --operator ask --store`"),
    (["--cells", "2", "--products", "2", "--faults", "nonsense"], "unknown fault kind"),
])
def test_bad_fleet_options_are_exit_2(tmp_path, args, said):
    store = tmp_path / "f.sqlite"
    r = recall("fleet", *args, "--store", str(store))
    assert r.returncode == 2 and said in r.stderr and not store.exists()


def test_a_store_lost_during_a_retrieval_stops_the_product_exit_8_not_a_crash(tmp_path, monkeypatch, capsys):
    from recall.kb.episodes.store_base import StoreError, StoreLogic
    from recall.repl.cli import main

    def lost(self, *a, **k):
        raise StoreError(f"{self.path}: the connection was lost and not regained in 1 s (RECALL_STORE_TIMEOUT)")
    monkeypatch.setattr(StoreLogic, "matching", lost)      # the cells are forked: they inherit it
    rc = main(["fleet", "--cells", "1", "--products", "2", "--seed", "1", "--store", str(tmp_path / "s.sqlite"),
               "--json"])
    captured = capsys.readouterr()
    data = json.loads(captured.out)
    assert rc == 8, captured.err
    assert data["crashes"] == 0 and data["store_lost"] >= 1 and data["completed"] < data["products"]
    assert "stopped: the episode store was lost during a retrieval" in captured.err
