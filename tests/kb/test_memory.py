"""The episode store: retrieval by unification, most specific first; crash safety."""
import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.episodes.store import EpisodeStore, StoreError
from recall.lang import Engine, read_term
from recall.lang.writer import writeq


def term(text):
    return read_term(text)[0]


def episode(text):
    t = term(text)
    return t.args


@pytest.fixture
def store(tmp_path):
    with EpisodeStore(tmp_path / "episodes.sqlite") as s:
        yield s


def test_round_trip_keeps_shared_variables(store):
    fop, fdg, skel, details = episode(
        "e(assemble(R,T,O2,C2,P,Prod,F), defective_assembly(O1,C1,Prod,F), [[place(O2),[]],[pick(X),[object_type(X,P)]]], [])")
    store.add(fop, fdg, skel, details)
    (got,) = list(store.all())
    assert writeq(got.skeleton).count("_") > 0
    e = Engine()
    found = store.retrieve(e, term("assemble(scara,gp_2,o76,cb1,cross_bar,cranfield,fix_1)"),
                           term("defective_assembly(o66,sp1,cranfield,fix_1)"))
    assert found is not None
    assert writeq(found.skeleton).startswith("[[place(o76),[]],[pick(")
    assert "object_type(_" in writeq(found.skeleton) and "cross_bar" in writeq(found.skeleton)


def test_a_stored_episode_is_parsed_once_then_read_from_the_parse_cache(tmp_path, monkeypatch):
    """Every recovery reads the store's episodes: the second read of the same
    text (a later run) comes from the parse cache, with variables shared as
    stored; a corrupt cache entry is parsed again."""
    import re

    import recall.lang.reader as reader

    def shape(t):
        names = {}
        return re.sub(r"_\d+", lambda m: names.setdefault(m.group(), f"V{len(names)}"), writeq(t))
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    with EpisodeStore(tmp_path / "e.sqlite") as s:
        s.add(*episode("e(assemble(R,T,O,C,P,Prod,F), defective_part(O), [[place(O),[]],[pick(X),[t(X,P)]]], [])"))
        first = shape(next(iter(s.all())).skeleton)
        parse = reader.read_items

        def no_parser(*a, **k):
            raise AssertionError("parsed again")
        monkeypatch.setattr(reader, "read_items", no_parser)
        (again,) = list(s.all())
        assert shape(again.skeleton) == first and shape(again.fop) == "assemble(V0,V1,V2,V3,V4,V5,V6)"
        for entry in (tmp_path / "cache").glob("*.bin"):
            data = bytearray(entry.read_bytes())
            data[-3] ^= 0xFF
            entry.write_bytes(bytes(data))
        monkeypatch.setattr(reader, "read_items", parse)
        (third,) = list(s.all())
        assert shape(third.skeleton) == first


def test_most_specific_first_and_no_match(store):
    general = episode("e(assemble(R,T,O2,C2,P,Prod,F), defective_assembly(O1,C1,Prod,F), [general], [])")
    special = episode("e(assemble(R,T,O2,cb1,P,Prod,F), defective_assembly(O1,sp1,Prod,F), [special], [])")
    other = episode("e(pick(R,T,O), tool_breakdown(T), [other], [])")
    store.add(*general)
    store.add(*special)
    store.add(*other)
    e = Engine()
    fop = term("assemble(scara,gp_2,o76,cb1,cross_bar,cranfield,fix_1)")
    assert writeq(store.retrieve(e, fop, term("defective_assembly(o66,sp1,cranfield,fix_1)")).skeleton) == "[special]"
    e.undo_to(0)
    assert writeq(store.retrieve(e, fop, term("defective_assembly(o66,peg1,cranfield,fix_1)")).skeleton) == "[general]"
    e.undo_to(0)
    assert store.retrieve(e, fop, term("tool_breakdown(gp_2)")) is None


def test_thousands_of_episodes_retrieve_through_the_index(store):
    batch = []
    for i in range(3000):
        batch.append(episode(f"e(op{i % 50}(A,B), diag{i % 7}(A), [s{i}], [])") + (None,))
    store.add_many([(a, b, c, d, s) for a, b, c, d, s in batch])
    plan = store.conn.execute("EXPLAIN QUERY PLAN SELECT id FROM episodes WHERE fop_name=? AND fop_arity=?"
                              " AND fdg_name=? AND fdg_arity=?", ("op3", 2, "diag3", 1)).fetchall()
    assert "episodes_key" in " ".join(str(r) for r in plan)
    e = Engine()
    found = store.retrieve(e, term("op3(x, y)"), term("diag3(x)"))
    assert found is not None and writeq(found.skeleton) == "[s2803]"      # newest among equals


def test_a_killed_writer_leaves_the_store_intact(tmp_path):
    path = tmp_path / "episodes.sqlite"
    with EpisodeStore(path) as s:
        s.add(*episode("e(a(X), b(X), [kept], [])"))
    writer = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {os.getcwd()!r})
        from recall.kb.episodes.store import EpisodeStore
        from recall.lang import read_term
        s = EpisodeStore({str(path)!r})
        cur = s.conn.cursor()
        cur.execute("BEGIN IMMEDIATE")
        for i in range(100000):
            cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity, term, source, created)"
                        " VALUES ('a', 1, 'b', 1, 0, 'episode(a(X),b(X),[half],[])', NULL, 0)")
            if i == 500:
                print("writing", flush=True)
        time.sleep(60)
    """)
    proc = subprocess.Popen([sys.executable, "-c", writer], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    # a concurrent reader is not blocked and sees only committed episodes
    with EpisodeStore(path) as reader:
        assert reader.count() == 1
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with EpisodeStore(path) as s:
        assert [writeq(x.skeleton) for x in s.all()] == ["[kept]"]
        s.add(*episode("e(a(X), b(X), [after], [])"))
        assert s.count() == 2


def test_unopenable_store_is_a_clear_error(tmp_path):
    bad = tmp_path / "dir"
    bad.mkdir()
    with pytest.raises(StoreError) as info:
        EpisodeStore(bad)
    assert str(bad) in str(info.value)


# -- faults: every one is a StoreError naming the file and the cause -------------

def _filled(path, n=40):
    """A real store of `n` episodes (several pages), closed."""
    with EpisodeStore(path) as s:
        s.add_many([episode(f"e(op{i}(A, B), diag{i % 3}(A), [step{i}, {'x' * 200}], [])") + (None,)
                    for i in range(n)])
    return path


def _every_operation(path, **kw):
    """Open, count, list, retrieve, write: each either works or raises StoreError."""
    e = Engine()
    try:
        with EpisodeStore(path, **kw) as s:
            s.count()
            list(s.all())
            s.retrieve(e, term("op1(x, y)"), term("diag1(x)"))
            s.get(1)
            s.add(*episode("e(a(X), b(X), [new], [])"))
    except StoreError as exc:
        return str(exc)
    return None


def test_store_error_is_a_recall_error():
    from recall.lang import RecallError
    assert issubclass(StoreError, RecallError)


def test_a_directory_is_not_a_store(tmp_path):
    msg = _every_operation(tmp_path)
    assert msg == f"{tmp_path}: is a directory, not an episode store file"


@pytest.mark.parametrize("content, says", [
    (bytes(range(256)) * 40, "not a SQLite database"),
    (b"failure_situation(a, b, c, d).\n" * 100, "a text file"),
    ("caf\u00e9 na\u00efve\n".encode("latin-1") * 100, "not a SQLite database"),
])
def test_a_file_of_other_content_is_not_a_store_and_is_left_alone(tmp_path, content, says):
    path = tmp_path / "episodes.sqlite"
    path.write_bytes(content)
    msg = _every_operation(path)
    assert msg.startswith(f"{path}: not an episode store") and says in msg, msg
    assert path.read_bytes() == content


def test_another_sqlite_database_is_not_an_episode_store(tmp_path):
    import sqlite3
    path = tmp_path / "other.sqlite"
    with sqlite3.connect(path) as c:
        c.execute("CREATE TABLE customers (name TEXT)")
    msg = _every_operation(path)
    assert "not an episode store (no episodes table)" in msg
    with sqlite3.connect(path) as c:
        assert [r[0] for r in c.execute("SELECT name FROM sqlite_master")] == ["customers"]


@pytest.mark.parametrize("keep", [0.9, 0.5, 0.2, 120, 50])
def test_a_truncated_store_is_said_to_be_truncated(tmp_path, keep):
    path = _filled(tmp_path / "episodes.sqlite")
    data = path.read_bytes()
    size = int(len(data) * keep) if keep < 1 else keep
    path.write_bytes(data[:size])
    msg = _every_operation(path)
    assert msg is not None and "truncated" in msg and f"{size:,}" in msg, msg


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(where=st.floats(0, 1), junk=st.binary(min_size=1, max_size=3000))
def test_random_damage_never_escapes_as_anything_but_store_error(tmp_path, where, junk):
    path = tmp_path / "damaged.sqlite"
    for side in (path, Path(f"{path}-wal"), Path(f"{path}-shm")):
        side.unlink(missing_ok=True)
    _filled(path, 30)
    data = bytearray(path.read_bytes())
    at = int(where * (len(data) - 1))
    data[at:at + len(junk)] = junk
    path.write_bytes(bytes(data))
    _every_operation(path)          # any other exception fails the test


def test_a_locked_store_waits_a_bounded_time_then_names_the_holder(tmp_path):
    path = _filled(tmp_path / "episodes.sqlite", 3)
    holder = _hold_lock(path, seconds=30)
    try:
        with EpisodeStore(path, timeout=0.5) as s:
            assert s.count() == 3                 # readers are not blocked by the writer
            t0 = time.monotonic()
            with pytest.raises(StoreError) as info:
                s.add(*episode("e(a(X), b(X), [new], [])"))
            assert time.monotonic() - t0 < 5
        msg = str(info.value)
        assert f"locked by pid {holder.pid} ({sys.executable} -c" in msg and "nothing was stored" in msg
    finally:
        holder.kill()
        holder.wait()
    with EpisodeStore(path) as s:
        assert s.count() == 3


def test_a_lock_released_in_time_is_waited_for(tmp_path):
    path = _filled(tmp_path / "episodes.sqlite", 3)
    holder = _hold_lock(path, seconds=0.5)
    try:
        with EpisodeStore(path, timeout=20) as s:
            s.add(*episode("e(a(X), b(X), [after_wait], [])"))
            assert s.count() == 4
    finally:
        holder.wait()


def _hold_lock(path, seconds):
    code = textwrap.dedent(f"""
        import sqlite3, sys, time
        c = sqlite3.connect({str(path)!r}, isolation_level=None)
        c.execute("BEGIN IMMEDIATE")
        print("locked", flush=True)
        time.sleep({seconds})
        c.execute("COMMIT")
    """)
    proc = subprocess.Popen([sys.executable, "-c", code, "hold_lock"], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "locked"
    return proc


def test_eight_concurrent_writers_lose_nothing(tmp_path):
    path = tmp_path / "episodes.sqlite"
    EpisodeStore(path).close()
    writer = textwrap.dedent(f"""
        import sys
        from recall.kb.episodes.store import EpisodeStore
        from recall.lang import read_term
        w = int(sys.argv[1])
        with EpisodeStore({str(path)!r}, timeout=60) as s:
            for i in range(25):
                s.add(*read_term(f"e(op(w{{w}}, X), d(X), [s{{w}}_{{i}}], [])")[0].args)
    """)
    procs = [subprocess.Popen([sys.executable, "-c", writer, str(w)]) for w in range(8)]
    assert [p.wait(timeout=120) for p in procs] == [0] * 8
    with EpisodeStore(path) as s:
        skeletons = sorted(writeq(x.skeleton) for x in s.all())
    assert skeletons == sorted(f"[s{w}_{i}]" for w in range(8) for i in range(25))


@pytest.mark.parametrize("delay", [0.0, 0.05, 0.15, 0.3, 0.6])
def test_kill_9_anywhere_in_a_series_of_writes_leaves_the_store_intact(tmp_path, delay):
    import sqlite3
    path = tmp_path / "episodes.sqlite"
    EpisodeStore(path).close()
    writer = textwrap.dedent(f"""
        from recall.kb.episodes.store import EpisodeStore
        from recall.lang import read_term
        with EpisodeStore({str(path)!r}) as s:
            print("open", flush=True)
            for i in range(100000):
                s.add_many([read_term(f"e(op(X), d(X), [s{{i}}_{{k}}], [])")[0].args + (None,) for k in range(3)])
                print(i, flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", writer], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "open"
    time.sleep(delay)
    os.kill(proc.pid, signal.SIGKILL)
    done = [line for line in proc.stdout.read().split("\n") if line.strip()]
    proc.wait()
    with sqlite3.connect(path) as c:
        assert c.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    with EpisodeStore(path) as s:
        count = s.count()
        assert count % 3 == 0                     # whole transactions only
        assert count // 3 in (len(done), len(done) + 1)
        s.add(*episode("e(a(X), b(X), [after], [])"))


# -- read-only, immutable, full: real file systems and permissions ---------------

def _unprivileged(code, *args):
    """Run `code` where file permissions apply: as root, without the
    capabilities that override them (setpriv drops them from the bounding set)."""
    argv = [sys.executable, "-c", code, *args]
    if os.geteuid() == 0:
        if shutil.which("setpriv") is None:
            pytest.skip("running as root and setpriv is missing: permissions cannot be tested")
        argv = ["setpriv", "--bounding-set=-dac_override,-dac_read_search,-fowner"] + argv
    return subprocess.run(argv, capture_output=True, text=True, timeout=60)


PROBE = textwrap.dedent("""
    import sys
    from recall.kb.episodes.store import EpisodeStore, StoreError
    from recall.lang import read_term
    with EpisodeStore(sys.argv[1]) as s:
        print("count", s.count())
        try:
            s.add(*read_term("e(a(X), b(X), [new], [])")[0].args)
            print("stored")
        except StoreError as e:
            print("error", e)
""")


@pytest.mark.parametrize("file_mode, dir_mode, cause", [
    (0o444, 0o755, "no write permission on the file"),
    (0o666, 0o555, "no write permission on its directory, where SQLite keeps the -wal and -shm files"),
])
def test_a_read_only_store_is_read_and_a_write_says_why_not(tmp_path, file_mode, dir_mode, cause):
    home = tmp_path / "store"
    home.mkdir()
    path = _filled(home / "episodes.sqlite", 5)
    path.chmod(file_mode)
    home.chmod(dir_mode)
    try:
        r = _unprivileged(PROBE, str(path))
    finally:
        home.chmod(0o755)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == ["count 5", f"error {path}: the episode store is read-only ({cause}); "
                                     "nothing was stored"], r.stderr


def test_an_immutable_store_is_read_and_a_write_says_immutable(tmp_path):
    path = _filled(tmp_path / "episodes.sqlite", 5)
    if subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not permitted here")
    try:
        r = subprocess.run([sys.executable, "-c", PROBE, str(path)], capture_output=True, text=True, timeout=60)
    finally:
        subprocess.run(["chattr", "-i", str(path)])
    assert r.stdout.splitlines() == ["count 5", f"error {path}: the episode store is read-only "
                                     "(the file is immutable (chattr +i)); nothing was stored"], r.stderr


@contextlib.contextmanager
def _mount(target, *options):
    target.mkdir(exist_ok=True)
    r = subprocess.run(["mount", *options, str(target)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot mount here: {r.stderr.strip()}")
    try:
        yield target
    finally:
        subprocess.run(["umount", "-l", str(target)], capture_output=True)


def test_a_store_on_a_read_only_file_system_is_read(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    path = _filled(src / "episodes.sqlite", 5)
    with _mount(tmp_path / "ro", "--bind", str(src)) as ro:
        r = subprocess.run(["mount", "-o", "remount,ro,bind", str(ro)], capture_output=True, text=True)
        if r.returncode != 0:
            pytest.skip(f"cannot remount read-only: {r.stderr.strip()}")
        r = subprocess.run([sys.executable, "-c", PROBE, str(ro / path.name)], capture_output=True,
                           text=True, timeout=60)
    assert r.stdout.splitlines() == ["count 5", f"error {ro / path.name}: the episode store is read-only "
                                     "(the file system is mounted read-only); nothing was stored"], r.stderr


def test_a_full_file_system_is_said_and_the_stored_episodes_survive(tmp_path):
    with _mount(tmp_path / "tiny", "-t", "tmpfs", "-o", "size=1m", "tmpfs") as tiny:
        path = tiny / "episodes.sqlite"
        stored = 0
        with pytest.raises(StoreError) as info:
            with EpisodeStore(path) as s:
                for i in range(10_000):
                    s.add(*episode(f"e(op{i}(A), d(A), [{'y' * 1000}, n{i}], [])"))
                    stored += 1
        assert "no space left" in str(info.value) and "nothing was stored" in str(info.value), info.value
        assert stored > 10
        with EpisodeStore(path, readonly=True) as s:
            assert s.count() == stored


# -- the schema's version; files that are not store files (issue 28, item 5) --

def _foreign(path, wal=False):
    import sqlite3
    with sqlite3.connect(path) as c:
        c.execute("CREATE TABLE customers (name TEXT)")
        c.execute("INSERT INTO customers VALUES ('ada')")
    if wal:
        assert c.execute("PRAGMA journal_mode=WAL").fetchone()[0] == "wal"
    c.close()
    assert path.read_bytes()[18:20] == (b"\x02\x02" if wal else b"\x01\x01")
    for side in ("-wal", "-shm"):
        assert not Path(f"{path}{side}").exists()
    return path.read_bytes()


def _user_version(path):
    import sqlite3
    c = sqlite3.connect(f"file:{path}?mode=ro&immutable=1", uri=True)
    try:
        return c.execute("PRAGMA user_version").fetchone()[0]
    finally:
        c.close()


def _side_files(path):
    return [p.name for p in path.parent.iterdir() if p.name != path.name and p.name.startswith(path.name)]


@pytest.mark.parametrize("wal", [False, True])
@pytest.mark.parametrize("readonly", [False, True])
def test_a_foreign_sqlite_database_is_refused_byte_for_byte_untouched(tmp_path, wal, readonly):
    path = tmp_path / "other.sqlite"
    before = _foreign(path, wal)
    with pytest.raises(StoreError, match="not an episode store"):
        EpisodeStore(path, readonly=readonly)
    assert path.read_bytes() == before and _side_files(path) == []


def test_a_new_store_has_the_schema_version(tmp_path):
    from recall.kb.episodes.store import SCHEMA_VERSION
    with EpisodeStore(tmp_path / "s.sqlite") as s:
        assert s.count() == 0
    assert SCHEMA_VERSION == 2 and _user_version(tmp_path / "s.sqlite") == 2


def test_a_store_made_before_the_version_is_migrated_forward_when_written(tmp_path):
    import sqlite3

    from recall.kb.episodes.store import SCHEMA
    path = tmp_path / "old.sqlite"
    with sqlite3.connect(path) as c:         # what recall made before the version was kept
        c.execute("PRAGMA journal_mode=WAL")
        c.executescript(SCHEMA)
        c.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity, term, created)"
                  " VALUES ('f', 1, 'd', 1, 4, 'episode(f(a), d(b), [], [])', 0)")
    c.close()
    assert _user_version(path) == 0
    with EpisodeStore(path, readonly=True) as s:
        assert s.count() == 1
    assert _user_version(path) == 0          # reading migrates nothing
    with EpisodeStore(path) as s:
        assert [writeq(e.fop) for e in s.all()] == ["f(a)"]
        s.add(*episode("e(f(x), d(y), [], [])"))
    assert _user_version(path) == 2
    with EpisodeStore(path) as s:
        assert s.count() == 2
        assert [e.record.learned for e in s.all()] == [1, 1]


@pytest.mark.parametrize("readonly", [False, True])
def test_a_store_of_a_newer_version_is_refused_by_name_and_left_alone(tmp_path, readonly):
    import sqlite3
    path = _filled(tmp_path / "new.sqlite", 3)
    for side in ("-wal", "-shm"):
        Path(f"{path}{side}").unlink(missing_ok=True)
    with sqlite3.connect(path) as c:
        c.execute("PRAGMA journal_mode=DELETE")
        c.execute("PRAGMA user_version=7")
    c.close()
    before = path.read_bytes()
    with pytest.raises(StoreError) as info:
        EpisodeStore(path, readonly=readonly)
    assert "schema version 7, newer than version 2" in str(info.value)
    assert path.read_bytes() == before and _side_files(path) == []


@pytest.mark.parametrize("make, says", [
    (lambda d: os.mkfifo(d / "fifo") or d / "fifo", "is a FIFO (named pipe)"),
    (lambda d: Path("/dev/null"), "is a character device"),
    (lambda d: "", "an empty path"),
])
@pytest.mark.parametrize("readonly", [False, True])
def test_devices_fifos_and_the_empty_path_are_refused_before_anything_is_opened(tmp_path, make, says, readonly):
    path = make(tmp_path)
    before = sorted(os.listdir(tmp_path))
    with pytest.raises(StoreError, match=re.escape(says)):
        EpisodeStore(path, readonly=readonly)
    assert sorted(os.listdir(tmp_path)) == before
    assert not any(Path(f"/dev/null{side}").exists() for side in ("-journal", "-wal", "-shm"))


def test_one_unreadable_episode_is_skipped_with_a_warning(tmp_path, caplog):
    import sqlite3
    path = tmp_path / "s.sqlite"
    with EpisodeStore(path) as s:
        s.add(*episode("e(f(a), d(b), [one], [])"))
        s.add(*episode("e(f(a), d(b), [two], [])"))
        s.add(*episode("e(f(a), d(b), [three], [])"))
    c = sqlite3.connect(path)
    c.execute("UPDATE episodes SET term = 'episode(f(a), d(b), [' WHERE id = 2")
    c.execute("UPDATE episodes SET term = CAST(X'ff00fe' AS TEXT) WHERE id = 3")
    c.commit()
    c.close()
    with EpisodeStore(path) as s, caplog.at_level("WARNING"):
        found = s.matching(Engine(), term("f(a)"), term("d(b)"))
        assert [e.id for e in found] == [1] and [e.id for e in s.all()] == [1]
        with pytest.raises(StoreError, match="episode 2 is unreadable"):
            s.get(2)
    said = sorted(r.getMessage() for r in caplog.records if "unreadable" in r.getMessage())
    assert len(said) == 2 and "episode 2 is unreadable" in said[0] and "syntax error" in said[0]
    assert "episode 3 is unreadable: its text is not UTF-8" in said[1]
