"""One episode store, two backends: SQLite files and PostgreSQL databases
behave alike (learning, merging, records, retirement, forgetting, schema
versions, refusals), copy between each other, and stay whole under
concurrent writers; the server backend reconnects after a restart and
never shows a password."""
from __future__ import annotations

import multiprocessing
import sqlite3

import pytest
from pg_server import pg_url_or_skip, with_database

from recall.kb.episodes import check_store, copy_store, redact
from recall.kb.episodes.store import RETIRE_AFTER, EpisodeStore, NotAStore, StoreError
from recall.lang import Engine, read_term


def parts(text: str) -> tuple:
    return read_term(text)[0].args


EPISODE = "e(f(X, Y), d(X), [[pick(Y), []]], details([], [], []))"
RENAMED = "e(f(P, Q), d(P), [[pick(Q), []]], details([], [], []))"
OTHER = "e(f(P, Q), d(P), [[pick(P), []]], details([], [], []))"


@pytest.fixture(params=["sqlite", "postgresql"])
def location(request, tmp_path):
    if request.param == "sqlite":
        return str(tmp_path / "s.sqlite")
    return pg_url_or_skip()


@pytest.fixture
def pg_url():
    return pg_url_or_skip()


def test_both_backends_learn_merge_record_retire_and_forget_alike(location):
    with EpisodeStore(location) as s:
        assert s.schema_version() == 2
        assert s.learn(*parts(EPISODE)) == (1, None)
        assert s.learn(*parts(RENAMED)) == (1, "same")
        assert s.learn(*parts(OTHER)) == (2, None)
        # a more general one replaces those it covers, their records summed
        general, how = s.learn(*parts("e(f(P, Q), d(P), [[pick(_), []]], details([], [], []))"))
        assert how == "specific" and s.count() == 1 and s.get(general).record.learned == 4
        engine = Engine()
        fop, fdg = read_term("k(f(a, b), d(a))")[0].args
        assert [e.id for e in s.matching(engine, fop, fdg)] == [general]
        assert s.record_uses([general], general, now=5.0) == []
        r = s.get(general).record
        assert (r.retrieved, r.worked, r.last_used) == (1, 1, 5.0)
        retired = [s.record_uses([general], None, now=6.0 + k) for k in range(RETIRE_AFTER)]
        assert retired[-1] == [general] and s.matching(engine, fop, fdg) == []
        assert [e.id for e in s.all()] == [general]
        assert s.forget(general) and not s.forget(general) and s.count() == 0


def test_copy_between_backends_keeps_episodes_and_records_and_a_second_copy_changes_nothing(tmp_path, pg_url):
    src = tmp_path / "a.sqlite"
    with EpisodeStore(src) as s:
        a, _ = s.learn(*parts(EPISODE))
        s.learn(*parts(OTHER))
        s.record_uses([a], a, now=7.0)
    first = copy_store(src, pg_url)
    assert (first.read, first.new, first.merged) == (2, 2, 0)
    again = copy_store(src, pg_url)
    assert (again.read, again.new, again.merged) == (2, 0, 2)
    back = tmp_path / "b.sqlite"
    copy_store(pg_url, back)
    with EpisodeStore(src, readonly=True) as x, EpisodeStore(back, readonly=True) as y:
        assert [(e.id, e.record) for e in x.all()] == [(e.id, e.record) for e in y.all()]
        assert check_store(y)["unique"]


def test_a_newer_postgresql_store_is_refused_and_left_as_it_was(pg_url):
    with EpisodeStore(pg_url) as s:
        s.learn(*parts(EPISODE))
        s.conn.execute("UPDATE recall_store SET value = '3' WHERE name = 'schema_version'")
    for readonly in (True, False):
        with pytest.raises(NotAStore, match="schema version 3, newer"):
            EpisodeStore(pg_url, readonly=readonly)
    import psycopg
    with psycopg.connect(pg_url) as c:
        assert c.execute("SELECT value FROM recall_store WHERE name='schema_version'").fetchone()[0] == "3"
        assert c.execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == 1


def test_a_database_that_is_not_a_store_is_refused_and_left_as_it_was(pg_url):
    import psycopg
    with psycopg.connect(pg_url, autocommit=True) as c:
        c.execute("CREATE TABLE invoices (n INTEGER)")
    with pytest.raises(NotAStore, match="not an episode store .*invoices"):
        EpisodeStore(pg_url)
    with psycopg.connect(pg_url) as c:
        tables = {r[0] for r in c.execute("SELECT table_name FROM information_schema.tables "
                                          "WHERE table_schema = 'public'")}
    assert tables == {"invoices"}


def test_an_empty_database_is_no_store_to_read(pg_url):
    with pytest.raises(StoreError, match="no episode store there"):
        EpisodeStore(pg_url, readonly=True)


def test_an_older_postgresql_store_is_read_written_only_after_migrate(pg_url):
    import psycopg

    from recall.kb.episodes.store_postgres import create_schema
    with psycopg.connect(pg_url, autocommit=True) as c:
        with c.transaction(), c.cursor() as cur:
            create_schema(cur, version=1)
            text = "episode(f(X,Y),d(X),[[pick(Y),[]]],details([],[],[]))"
            cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity, term, "
                        "created) VALUES ('f', 2, 'd', 1, 2, %s, 1.0)", (text,))
    with EpisodeStore(pg_url) as s:
        assert s.schema_version() == 1
        assert [e.record.learned for e in s.all()] == [1]
        with pytest.raises(StoreError, match="recall episodes migrate"):
            s.learn(*parts(OTHER))
    with EpisodeStore(pg_url, readonly=True) as s:
        assert s.migrate() == (1, 2)
    with EpisodeStore(pg_url) as s:
        assert s.schema_version() == 2 and s.migrate() == (2, 2)
        assert s.learn(*parts(RENAMED)) == (1, "same") and s.get(1).record.learned == 2


def test_sqlite_schema_version_and_migrate_say_where_a_store_stands(tmp_path):
    path = tmp_path / "s.sqlite"
    with EpisodeStore(path) as s:
        assert s.schema_version() == 2 and s.migrate() == (2, 2)
    c = sqlite3.connect(path)
    c.execute("PRAGMA user_version=3")
    c.close()
    with pytest.raises(NotAStore, match="newer"):
        EpisodeStore(path)


def test_retrieval_sees_what_another_connection_committed(location):
    engine = Engine()
    fop, fdg = read_term("k(f(a, b), d(a))")[0].args
    with EpisodeStore(location) as reader, EpisodeStore(location) as writer:
        assert reader.matching(engine, fop, fdg) == []
        eid, _ = writer.learn(*parts(EPISODE))
        assert [e.id for e in reader.matching(engine, fop, fdg)] == [eid]


def _learner(location: str, text: str, barrier: multiprocessing.synchronize.Barrier, rounds: int, out) -> None:
    with EpisodeStore(location, timeout=60) as s:
        got = []
        for k in range(rounds):
            barrier.wait()
            got.append(s.learn(*parts(text.replace("pick", f"pick{k}"))))
        out.put(got)


@pytest.mark.parametrize("writers", [2, 4])
def test_concurrent_learners_of_one_family_end_with_one_episode_and_a_record_of_each(location, writers):
    """Writers released together learn equivalent episodes (renamings of
    one another) round after round: each round's family ends with one
    episode, learned once per writer; nothing lost, nothing doubled."""
    EpisodeStore(location).close()          # made first, so every writer opens an existing store
    rounds = 5
    ctx = multiprocessing.get_context("spawn")
    barrier, out = ctx.Barrier(writers), ctx.Queue()
    texts = [EPISODE, RENAMED, EPISODE.replace("X", "A"), RENAMED.replace("P", "B")]
    procs = [ctx.Process(target=_learner, args=(location, texts[i], barrier, rounds, out)) for i in range(writers)]
    for p in procs:
        p.start()
    results = [out.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    for k in range(rounds):
        hows = sorted(str(r[k][1]) for r in results)
        assert hows == ["None"] + ["same"] * (writers - 1)
        assert len({r[k][0] for r in results}) == 1
    with EpisodeStore(location, readonly=True) as s:
        assert s.count() == rounds
        assert all(e.record.learned == writers for e in s.all())
        report = check_store(s)
        assert report["unique"] and report["learned"] == rounds * writers


def test_the_url_is_printed_without_its_password():
    assert redact("postgresql://u:se%2Fcret@h:5/db?sslmode=require") == "postgresql://u:***@h:5/db?sslmode=require"
    assert redact("postgresql://u@h/db?password=x&sslmode=disable") == "postgresql://u@h/db?password=***&sslmode=disable"
    assert redact("postgresql://h/db") == "postgresql://h/db"


def test_a_wrong_password_and_an_unreachable_server_are_store_errors_without_the_password(pg_url):
    wrong = pg_url.replace("://recall:", "://recall:Wr0ngPass")
    with pytest.raises(StoreError) as e:
        EpisodeStore(wrong)
    assert "authentication failed" in str(e.value) and "Wr0ngPass" not in str(e.value)
    with pytest.raises(StoreError, match="unreachable") as e:
        EpisodeStore("postgresql://recall:SeCrEt@127.0.0.1:1/db", timeout=2)
    assert "SeCrEt" not in str(e.value)


def test_the_server_store_learns_live_of_another_cells_episode(pg_url):
    with EpisodeStore(pg_url) as waiting, EpisodeStore(pg_url) as other:
        waiting.listen()
        fop, fdg, _, _ = parts(EPISODE)
        assert waiting.wait_for_family(fop, fdg, timeout=0.2) is None
        other.learn(*parts("e(g(X), d(X), [], details([], [], []))"))          # another family: not told
        eid, _ = other.learn(*parts(EPISODE))
        assert waiting.wait_for_family(fop, fdg, timeout=10) == eid


def test_a_restarted_server_is_reconnected_to_and_nothing_is_lost_or_doubled(own_cluster):
    cluster, admin = own_cluster
    import psycopg
    with psycopg.connect(admin, autocommit=True) as c:
        c.execute("CREATE DATABASE fleet")
    url = with_database(admin, "fleet")
    with EpisodeStore(url, timeout=30) as s:
        s.learn(*parts(EPISODE))
        cluster.restart()
        assert s.learn(*parts(OTHER)) == (2, None)       # retried on a new connection
        assert s.count() == 2 and check_store(s)["unique"]
        cluster.pg_ctl("stop", "-m", "fast", "-w")
        with pytest.raises(StoreError, match="not regained"):
            s.timeout = 1
            s.learn(*parts("e(h(X), d(X), [], details([], [], []))"))
    cluster.pg_ctl("start", "-w", "-l", str(cluster.dir / "log"))
    with EpisodeStore(url) as s:
        assert s.count() == 2                            # the write that could not be made left nothing


def test_a_look_after_a_restart_is_made_on_a_new_connection_at_once_and_a_server_away_is_not_waited_for(own_cluster):
    """A look (timeout 0: the family watch made before a retrieval) that
    finds its connection gone tries a new one at once rather than give up."""
    import time
    cluster, admin = own_cluster
    with EpisodeStore(admin, timeout=30) as s:
        s.learn(*parts(EPISODE))
        cluster.restart()
        with s.looking():
            assert s.count() == 1
        assert s.connections_lost == 1
        cluster.pg_ctl("stop", "-m", "fast", "-w")
        t0 = time.monotonic()
        with s.looking(), pytest.raises(StoreError, match="unreachable"):
            s.count()
        assert time.monotonic() - t0 < 5


def test_a_watch_is_told_of_an_episode_stored_while_its_connection_was_away(own_cluster):
    """The server restarted: what another cell stores before the watching
    connection is made again was announced to nobody listening; the watch
    reads its family's mark after the new connection instead. (The first
    look may not see the old connection gone yet: psycopg reads the
    server's farewell there; the next look does.)"""
    from recall.kb.episodes.store_watch import FamilyWatch
    cluster, admin = own_cluster
    fop, fdg, _, _ = parts(EPISODE)
    with EpisodeStore(admin, timeout=30) as waiting, EpisodeStore(admin, timeout=30) as other:
        watch = FamilyWatch(waiting, fop, fdg)
        assert watch.arrived() is None
        cluster.restart()
        eid, _ = other.learn(*parts(EPISODE))          # other's connection made again first
        looks = [watch.arrived() for _ in range(3)]
        assert looks.count(eid) == 1 and set(looks) <= {eid, None}, looks


def test_without_psycopg_a_server_store_says_which_extra_to_install(monkeypatch, tmp_path):
    import sys
    monkeypatch.setitem(sys.modules, "psycopg", None)
    with pytest.raises(StoreError, match=r"pip install 'recall\[fleet\]'"):
        EpisodeStore("postgresql://u@127.0.0.1:1/db")
    with EpisodeStore(tmp_path / "s.sqlite") as s:        # SQLite needs nothing more
        assert s.count() == 0


def test_sqlite_writers_in_processes_lose_nothing(tmp_path):
    location = str(tmp_path / "s.sqlite")
    EpisodeStore(location).close()
    ctx = multiprocessing.get_context("spawn")
    barrier, out = ctx.Barrier(3), ctx.Queue()
    texts = [f"e(f{i}(X), d(X), [[pick(X), []]], details([], [], []))" for i in range(3)]
    procs = [ctx.Process(target=_learner, args=(location, t, barrier, 4, out)) for t in texts]
    for p in procs:
        p.start()
    [out.get(timeout=120) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    with EpisodeStore(location, readonly=True) as s:
        assert s.count() == 12 and check_store(s)["unique"]


def test_both_backends_tell_a_waiting_supervisor_of_its_familys_new_episode(location):
    """One interface (issue 26): wait_for_family since a family_mark, polled
    on SQLite, told by NOTIFY on PostgreSQL; 0 only looks."""
    fop, fdg, _, _ = parts(EPISODE)
    with EpisodeStore(location) as waiting, EpisodeStore(location) as other:
        before, _ = other.learn(*parts(EPISODE))         # stored before the mark: not news
        waiting.listen()
        mark = waiting.family_mark(fop, fdg)
        assert mark == {before: 1}
        assert waiting.wait_for_family(fop, fdg, 0, since=mark) is None
        other.learn(*parts("e(g(X), d(X), [], details([], [], []))"))          # another family
        assert waiting.wait_for_family(fop, fdg, 0.2, since=mark) is None
        eid, how = other.learn(*parts(OTHER))
        assert how is None and waiting.wait_for_family(fop, fdg, 30, since=mark) == eid
        mark = waiting.family_mark(fop, fdg)
        assert other.learn(*parts(RENAMED)) == (before, "same")             # learned again: news too
        assert waiting.wait_for_family(fop, fdg, 30, since=mark) == before


def test_a_family_watch_tells_each_arrival_once_and_a_lost_store_only_quiets_it(location):
    from recall.kb.episodes.store_watch import FamilyWatch
    fop, fdg, _, _ = parts(EPISODE)
    with EpisodeStore(location) as waiting, EpisodeStore(location) as other:
        watch = FamilyWatch(waiting, fop, fdg)
        assert watch.arrived() is None
        eid, _ = other.learn(*parts(EPISODE))
        assert watch.arrived(30) == eid and watch.arrived() is None
        calls = []

        def lost(*a, **k):
            calls.append(1)
            raise StoreError("gone")
        waiting.wait_for_family = lost
        assert watch.arrived() is None and watch.arrived() is None       # no error, and not asked again at once
        assert len(calls) == 1
