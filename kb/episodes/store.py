"""The episode store: learned failure-recovery episodes in SQLite.

An episode is stored as one term, `episode(FOp, FDg, Skeleton, Details)`, in
writeq text, so the variables it shares between its key and its skeleton
survive the round trip. Every write is one transaction: a writer killed
midway leaves the store as it was before. The database runs in WAL mode, so
readers never wait for a writer and never see half an episode.

Retrieval is by unification with the key: candidates are fetched by the names
and arities of the failed operation and the diagnosis (an index), then
unified; the most specific key (most non-variable subterms) comes first, the
newest among equals.

Every operation turns a SQLite or file-system failure into one `StoreError`
whose message names the file and the cause (a directory, not a database,
corrupt or truncated, read-only, immutable, full, locked by whom), found by
`store_faults.diagnose`. A store that cannot be written is still read; a
store locked by a writer is waited for a bounded time
(`$RECALL_STORE_TIMEOUT` seconds, default 10), then the error names the
process that holds the lock.

Each episode has a record: how often it was learned (a demonstration merged
into it counts), retrieved (its skeleton tried for a supervised failure),
how often its plan worked (executed on the cell, the cell reached the state
the plan expected), its failures in a row since it last worked, when it was
last used, and when it was retired. Memory organization (`learn`):

  * merge -- learning an episode equivalent to a stored one (the same key,
    skeleton and info facts up to a renaming of variables, or one subsumes
    the other: kb.episodes.memory) stores nothing new: the more general of
    the two is kept under the stored id, its `learned` count goes up by
    one, and it is un-retired (a new demonstration shows it works);
  * retirement -- an episode whose plan has failed RETIRE_AFTER times in a
    row (retrieved, and no plan from its skeleton, or a plan the cell did
    not complete) is retired: it stays in the store, listed and exported,
    but is no longer retrieved, until it is learned again or imported;
    `forget` deletes an episode.

The schema is versioned by SQLite's `PRAGMA user_version` (SCHEMA_VERSION,
now 2: version 2 added the record's columns). A new store gets it in the
transaction that creates its table. An older store is migrated forward in
place, in one transaction, the first time it is opened for writing: one
made before the version was kept (user_version 0, an `episodes` table with
recall's columns) is version 1, and version 1 gets the record's columns
(every old episode learned once, never retrieved); opened for reading only
it is read as it is (its records read as those defaults). A store of a
newer version is refused by name. An existing file is checked through a
read-only connection (or an immutable one, which creates no -wal/-shm
files) before anything that changes it -- WAL mode, the schema, the
version -- so a file that is refused is left byte for byte as it was.
Device files, FIFOs, sockets and the command's own standard streams are
refused before anything is opened.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sqlite3
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar
from urllib.parse import quote

from recall.kb.episodes import memory, store_faults
from recall.lang import Engine, RecallError, read_term
from recall.lang.terms import Struct, Var, deref, functor_key
from recall.lang.writer import Writer

log = logging.getLogger(__name__)

SCHEMA = """
CREATE TABLE IF NOT EXISTS episodes (
    id          INTEGER PRIMARY KEY AUTOINCREMENT,
    fop_name    TEXT NOT NULL,
    fop_arity   INTEGER NOT NULL,
    fdg_name    TEXT NOT NULL,
    fdg_arity   INTEGER NOT NULL,
    specificity INTEGER NOT NULL,
    term        TEXT NOT NULL,
    source      TEXT,
    created     REAL NOT NULL
);
CREATE INDEX IF NOT EXISTS episodes_key
    ON episodes (fop_name, fop_arity, fdg_name, fdg_arity);
"""
# version 1 -> 2: the record of each episode
RECORD_SCHEMA = """
ALTER TABLE episodes ADD COLUMN learned INTEGER NOT NULL DEFAULT 1;
ALTER TABLE episodes ADD COLUMN retrieved INTEGER NOT NULL DEFAULT 0;
ALTER TABLE episodes ADD COLUMN worked INTEGER NOT NULL DEFAULT 0;
ALTER TABLE episodes ADD COLUMN failed_in_row INTEGER NOT NULL DEFAULT 0;
ALTER TABLE episodes ADD COLUMN last_used REAL;
ALTER TABLE episodes ADD COLUMN retired REAL
"""
SCHEMA_VERSION = 2         # PRAGMA user_version of the stores this recall makes and reads
COLUMNS = {"id", "fop_name", "fop_arity", "fdg_name", "fdg_arity", "specificity", "term", "source", "created"}
RECORD_COLUMNS = ("learned", "retrieved", "worked", "failed_in_row", "last_used", "retired")
RECORD_DEFAULTS = "1, 0, 0, 0, NULL, NULL"   # the record of an episode of a version-1 store read as it is
RETIRE_AFTER = 3           # failures in a row that retire an episode

DEFAULT_TIMEOUT = 10.0      # seconds to wait for a store another process has locked
_POLL = 0.05                # SQLite's own busy wait per attempt; the loop here bounds the total
# an episode's columns, its texts as bytes: one damaged text is then one
# unreadable episode (skipped), not a failed query; then its record
_FIELDS = "id, CAST(term AS BLOB), CAST(source AS BLOB)"
_TELL_AFTER = 0.5           # a wait longer than this is said on stderr (who holds the lock)

T = TypeVar("T")


class StoreError(RecallError):
    """The store cannot be opened, read or written (the message says which file and why)."""


class NotAStore(StoreError):
    """The file is a database, but not an episode store this recall can use
    (another schema, or a newer version of this one)."""


@dataclass(frozen=True)
class Record:
    """What the store knows of an episode's use (see the module's docstring)."""

    learned: int = 1
    retrieved: int = 0
    worked: int = 0
    failed_in_row: int = 0
    last_used: float | None = None
    retired: float | None = None

    def to_json(self) -> dict[str, Any]:
        return {"learned": self.learned, "uses": self.retrieved, "successes": self.worked,
                "failed_in_row": self.failed_in_row, "last_used": self.last_used, "retired": self.retired}


@dataclass
class StoredEpisode:
    id: int
    fop: Any
    fdg: Any
    skeleton: Any
    details: Any
    source: str | None
    record: Record = Record()

    @property
    def key(self) -> tuple[Any, Any]:
        return self.fop, self.fdg


def default_store_path() -> Path:
    """Per-user data directory: $XDG_DATA_HOME/recall, else ~/.local/share/recall."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "recall" / "episodes.sqlite"


def default_timeout() -> float:
    """$RECALL_STORE_TIMEOUT (seconds) or DEFAULT_TIMEOUT."""
    try:
        value = float(os.environ.get("RECALL_STORE_TIMEOUT", DEFAULT_TIMEOUT))
    except ValueError:
        return DEFAULT_TIMEOUT
    return value if value >= 0 and value == value else DEFAULT_TIMEOUT


def specificity(t: Any) -> int:
    """How constrained a key is: its non-variable subterms."""
    count = 0
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            continue
        count += 1
        if type(x) is Struct:
            stack.extend(x.args)
    return count




def _busy(exc: sqlite3.Error) -> bool:
    return getattr(exc, "sqlite_errorcode", None) in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED) \
        or "locked" in str(exc)


class EpisodeStore:
    """One episode store file. `readonly=True` never writes (nor creates) it;
    otherwise a store that turns out not to be writable is opened for reading
    and a write says why it cannot be done."""

    def __init__(self, path: str | os.PathLike | None = None, *, readonly: bool = False,
                 timeout: float | None = None) -> None:
        if path is not None and os.fspath(path) == "":
            raise StoreError("an empty path names no episode store")
        self.path = Path(path) if path is not None else default_store_path()
        self.timeout = default_timeout() if timeout is None else timeout
        self.readonly = readonly
        self.cannot_write = f"{self.path}: the episode store was opened for reading only"
        self.conn: sqlite3.Connection | None = None
        self._skipped: set[int] = set()     # unreadable episodes already warned of
        self._has_record = False            # the episodes table has the record's columns (version 2)
        unusable = store_faults.not_a_store_file(self.path)
        if unusable:
            raise StoreError(f"{self.path}: {unusable}")
        if self.path.is_dir():
            raise StoreError(f"{self.path}: is a directory, not an episode store file")
        existed = self.path.exists() and self.path.stat().st_size > 0
        if readonly and not self.path.exists():
            raise StoreError(f"{self.path}: no episode store there (nothing has been learned)")
        try:
            self._open(existed)
        except BaseException:
            self.close()
            raise

    # -- opening ----------------------------------------------------------------
    def _open(self, existed: bool) -> None:
        if existed:
            problem = store_faults.not_a_database(self.path)
            if problem:
                raise StoreError(f"{self.path}: not an episode store: {problem}")
            # SQLite reads the pages missing from a truncated file as zeros;
            # the header's page count tells (unless a write-ahead log still
            # holds pages that a checkpoint will write).
            short = None if self._wal_has_pages() else store_faults.truncation(self.path)
            if short:
                raise StoreError(f"{self.path}: the episode store is corrupt (truncated: {short}); "
                                 f"{store_faults.MOVE_ASIDE}")
            self._check_first()
        if not self.readonly:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise StoreError(f"{self.path}: cannot create the store's directory: "
                                 f"{exc.strerror or exc}") from None
            try:
                self._connect("rwc")
                self._guarded(self._prepare_for_writing)
                return
            except StoreError as exc:
                if not existed:
                    raise
                cannot_write = exc
            # An existing store that cannot be written (read-only, immutable,
            # a full disk) is still read; a write then says why it cannot be.
            self.close()
            self.readonly = True
            self.cannot_write = str(cannot_write)
            try:
                self._open_for_reading()
            except StoreError:
                raise cannot_write from None
            log.info("%s; opened for reading only", cannot_write)
            return
        self._open_for_reading()

    def _connect(self, mode: str, immutable: bool = False) -> None:
        uri = f"file:{quote(str(self.path.absolute()))}?mode={mode}" + ("&immutable=1" if immutable else "")
        try:
            self.conn = sqlite3.connect(uri, uri=True, timeout=_POLL, isolation_level=None)
        except sqlite3.Error as exc:
            raise self._error(exc) from None

    def _check_first(self) -> None:
        """An existing file, checked read-only before a connection that may
        change anything (the writing one's WAL mode, schema and version; the
        reading one's -wal and -shm files): a foreign database or a store of
        a newer version is refused as it is. A file in WAL mode without its
        -wal file is read as immutable, since a read-only connection would
        leave -wal and -shm files beside it."""
        immutable = store_faults.in_wal_mode(self.path) and not Path(f"{self.path}-wal").exists()
        try:
            self._connect("ro", immutable=immutable)
            self._guarded(lambda: self._check_schema(allow_empty=True))
        except NotAStore:
            raise
        except StoreError as exc:
            # not readable this way (a permission, a lock, a -wal file that
            # appeared meanwhile): the writing connection says what is wrong
            log.debug("%s: read-only check skipped: %s", self.path, exc)
        finally:
            self.close()

    def _prepare_for_writing(self) -> None:
        assert self.conn is not None
        self._check_schema(allow_empty=True)        # again: the file may have been made meanwhile
        self.conn.execute("PRAGMA journal_mode=WAL")
        self.conn.execute("PRAGMA synchronous=NORMAL")
        if self._version() == SCHEMA_VERSION:
            return
        # a new store, or an older one (its table and columns checked above):
        # made the current version in place, in one transaction
        with self._immediate() as cur:
            self._check_schema(allow_empty=True)
            for statement in SCHEMA.split(";"):
                if statement.strip():
                    cur.execute(statement)
            if not self._has_record:
                for statement in RECORD_SCHEMA.split(";"):
                    if statement.strip():
                        cur.execute(statement)
            cur.execute(f"PRAGMA user_version={SCHEMA_VERSION}")
        self._has_record = True

    def _version(self) -> int:
        assert self.conn is not None
        return self.conn.execute("PRAGMA user_version").fetchone()[0]

    def _open_for_reading(self) -> None:
        """Read-only: through SQLite's shared memory where it can be made,
        else (a read-only directory or medium) as an immutable file -- safe
        only when no write-ahead log holds episodes not yet in the file."""
        try:
            self._connect("ro")
            self._guarded(self._check_schema)
            return
        except StoreError as exc:
            first = exc
            self.close()
        if self._wal_has_pages():
            raise first
        self._connect("ro", immutable=True)
        self._guarded(self._check_schema)

    def _wal_has_pages(self) -> bool:
        try:
            return Path(f"{self.path}-wal").stat().st_size > 0
        except OSError:
            return False

    def _check_schema(self, allow_empty: bool = False) -> None:
        """The file is an episode store of a version this recall reads (or,
        with `allow_empty`, an empty database to make one in)."""
        version = self._version()
        if version > SCHEMA_VERSION:
            raise NotAStore(f"{self.path}: the episode store has schema version {version}, newer than "
                             f"version {SCHEMA_VERSION} that this recall reads and writes (made by a newer "
                             f"recall): use that recall, or another --store")
        tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if "episodes" not in tables:
            if allow_empty and version == 0 and not (tables - {"sqlite_sequence"}):
                self._has_record = False
                return
            raise NotAStore(f"{self.path}: a SQLite database, but not an episode store "
                             f"(no episodes table)")
        columns = {r[1] for r in self.conn.execute("PRAGMA table_info(episodes)")}
        needed = COLUMNS | set(RECORD_COLUMNS) if version >= 2 else COLUMNS
        if not needed <= columns:
            raise NotAStore(f"{self.path}: not an episode store: the episodes table lacks "
                             f"{', '.join(sorted(needed - columns))}")
        self._has_record = set(RECORD_COLUMNS) <= columns

    def close(self) -> None:
        if self.conn is not None:
            try:
                self.conn.close()
            except sqlite3.Error:
                pass
            self.conn = None

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- errors and waiting -----------------------------------------------------
    def _error(self, exc: BaseException) -> StoreError:
        return StoreError(f"{self.path}: {store_faults.diagnose(self.path, exc)}")

    def _guarded(self, operation: Callable[[], T]) -> T:
        """Run `operation`, retrying while another process holds the lock (up
        to the timeout); any other failure becomes a StoreError."""
        began = time.monotonic()
        deadline = began + self.timeout
        told = False
        while True:
            try:
                return operation()
            except StoreError:
                raise
            except sqlite3.Error as exc:
                if not _busy(exc):
                    raise self._error(exc) from None
                if time.monotonic() >= deadline:
                    holder = store_faults.lock_holder(self.path)
                    raise StoreError(f"{self.path}: the episode store is locked by {holder}; gave up "
                                     f"after {self.timeout:g} s (set RECALL_STORE_TIMEOUT to wait "
                                     f"longer)") from None
                if not told and time.monotonic() - began >= _TELL_AFTER:
                    log.warning("the episode store %s is locked by %s; waiting up to %g s",
                                self.path, store_faults.lock_holder(self.path), self.timeout)
                    told = True
                time.sleep(_POLL)
            except OSError as exc:
                raise self._error(exc) from None
            except UnicodeDecodeError:          # a damaged page where a text was
                raise StoreError(f"{self.path}: the episode store is corrupt (a stored text is not "
                                 f"UTF-8); {store_faults.MOVE_ASIDE}") from None

    def _rows(self, sql: str, params: tuple = ()) -> list[tuple]:
        assert self.conn is not None
        return self._guarded(lambda: self.conn.execute(sql, params).fetchall())

    # -- writing ----------------------------------------------------------------
    def add(self, fop: Any, fdg: Any, skeleton: Any, details: Any, source: str | None = None) -> int:
        """Store one episode in one transaction; returns its id."""
        return self.add_many([(fop, fdg, skeleton, details, source)])[0]

    def add_many(self, episodes: list[tuple[Any, Any, Any, Any, str | None]]) -> list[int]:
        """Store the episodes in one transaction (all or none), as they are
        (no merging: `learn` merges); returns their ids."""
        rows = [self._row(fop, fdg, skeleton, details, source) for fop, fdg, skeleton, details, source in episodes]
        return self._write(lambda cur: [self._insert(cur, row) for row in rows])

    def learn(self, fop: Any, fdg: Any, skeleton: Any, details: Any, source: str | None = None) -> tuple[int, str | None]:
        """Store a learned episode, merged with an equivalent stored one (see
        the module's docstring), in one transaction. Returns its id and how
        it was merged: None (stored anew), "same", "general" (the stored
        one was kept: it covers the new one) or "specific" (the new one
        replaced the stored ones it covers)."""
        row = self._row(fop, fdg, skeleton, details, source)
        return self._write(lambda cur: self._merge(cur, row, (fop, fdg, skeleton, details), learned=True))

    def import_episodes(self, episodes: list[tuple[Any, Any, Any, Any, str | None, Record]]) -> list[tuple[int, str | None]]:
        """Add exported episodes in one transaction (all or none), each with
        its record, merged as learning merges but without counting a
        demonstration: one a stored episode covers is left out (the stored
        one and its record stay as they are), so importing a store's own
        export changes nothing. Returns (id, how) for each, as `learn`."""
        def write(cur: sqlite3.Cursor) -> list[tuple[int, str | None]]:
            return [self._merge(cur, self._row(fop, fdg, sk, det, src), (fop, fdg, sk, det), learned=False,
                                record=rec) for fop, fdg, sk, det, src, rec in episodes]
        return self._write(write)

    def record_uses(self, tried: list[int], worked: int | None, now: float | None = None) -> list[int]:
        """One supervised use, in one small transaction: each episode of
        `tried` (their skeletons tried, in order) was retrieved once; `worked`
        (one of them, or None) led to a plan the cell completed, the others
        failed. Returns the ids this retired (RETIRE_AFTER failures in a row)."""
        if not tried or self.readonly or not self._has_record:
            return []
        now = time.time() if now is None else now

        def write(cur: sqlite3.Cursor) -> list[int]:
            retired = []
            for eid in dict.fromkeys(tried):
                ok = eid == worked
                cur.execute("UPDATE episodes SET retrieved = retrieved + 1, worked = worked + ?, "
                            "failed_in_row = CASE WHEN ? THEN 0 ELSE failed_in_row + 1 END, last_used = ? "
                            "WHERE id = ?", (int(ok), int(ok), now, eid))
                cur.execute("UPDATE episodes SET retired = ? WHERE id = ? AND retired IS NULL AND "
                            "failed_in_row >= ?", (now, eid, RETIRE_AFTER))
                if cur.rowcount:
                    retired.append(eid)
            return retired
        return self._write(write)

    def forget(self, id_: int) -> bool:
        """Delete the episode `id_`; False when there is none."""
        return self._write(lambda cur: cur.execute("DELETE FROM episodes WHERE id = ?", (id_,)).rowcount > 0)

    def _row(self, fop: Any, fdg: Any, skeleton: Any, details: Any, source: str | None) -> tuple:
        term = Struct("episode", (fop, fdg, skeleton, details))
        text = Writer(True).text(term)
        fop_name, fop_arity = functor_key(fop)
        fdg_name, fdg_arity = functor_key(fdg)
        return (fop_name, fop_arity, fdg_name, fdg_arity, specificity(fop) + specificity(fdg), text, source,
                time.time())

    def _write(self, operation: Callable[[sqlite3.Cursor], T]) -> T:
        """`operation(cursor)` in one write transaction; a failure stores nothing."""
        if self.readonly:
            raise StoreError(f"{self.cannot_write}; nothing was stored")

        def run() -> T:
            with self._immediate() as cur:
                return operation(cur)
        try:
            return self._guarded(run)
        except StoreError as exc:
            raise StoreError(f"{exc}; nothing was stored" if "nothing was stored" not in str(exc)
                             else str(exc)) from None

    def _insert(self, cur: sqlite3.Cursor, row: tuple, record: Record | None = None) -> int:
        cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity,"
                    " term, source, created) VALUES (?,?,?,?,?,?,?,?)", row)
        eid = cur.lastrowid
        if record is not None and self._has_record:
            cur.execute(f"UPDATE episodes SET {', '.join(c + ' = ?' for c in RECORD_COLUMNS)} WHERE id = ?",
                        (record.learned, record.retrieved, record.worked, record.failed_in_row,
                         record.last_used, record.retired, eid))
        return eid

    def _merge(self, cur: sqlite3.Cursor, row: tuple, episode: tuple, learned: bool,
               record: Record | None = None) -> tuple[int, str | None]:
        """Insert `row`, or merge it with the stored episodes of its functors
        that it is equivalent to (memory.relation), inside the caller's transaction."""
        new = memory.comparable(*episode)
        found = cur.execute(f"SELECT {self._fields()} FROM episodes WHERE fop_name=? AND fop_arity=? "
                            "AND fdg_name=? AND fdg_arity=? ORDER BY id", row[:4]).fetchall()
        covered: list[StoredEpisode] = []          # stored episodes the new one strictly subsumes
        for stored in self._readable(found):
            how = memory.relation(memory.comparable(stored.fop, stored.fdg, stored.skeleton, stored.details), new)
            if how in ("same", "general"):
                if learned:     # a new demonstration of it: counted, and it is in use again
                    cur.execute("UPDATE episodes SET learned = learned + 1, failed_in_row = 0, retired = NULL "
                                "WHERE id = ?", (stored.id,))
                return stored.id, how
            if how == "specific":
                covered.append(stored)
        if not covered:
            return self._insert(cur, row, record), None
        keep, rest = covered[0], covered[1:]
        r = [keep.record, *(c.record for c in rest)]
        cur.execute("UPDATE episodes SET specificity = ?, term = ?, source = ?, learned = ?, retrieved = ?, "
                    "worked = ?, failed_in_row = ?, last_used = ?, retired = ? WHERE id = ?",
                    (row[4], row[5], row[6], sum(x.learned for x in r) + int(learned),
                     sum(x.retrieved for x in r), sum(x.worked for x in r),
                     0 if learned else min(x.failed_in_row for x in r),
                     max((x.last_used for x in r if x.last_used is not None), default=None),
                     None if learned or any(x.retired is None for x in r) else keep.record.retired, keep.id))
        for c in rest:
            cur.execute("DELETE FROM episodes WHERE id = ?", (c.id,))
        return keep.id, "specific"

    @contextlib.contextmanager
    def _immediate(self) -> Iterator[sqlite3.Cursor]:
        """One write transaction, taken at once (BEGIN IMMEDIATE: a second
        writer waits for the lock here, not halfway), committed at the end,
        rolled back on any exception, Ctrl-C included."""
        assert self.conn is not None
        cur = self.conn.cursor()
        cur.execute("BEGIN IMMEDIATE")
        try:
            yield cur
            cur.execute("COMMIT")
        except BaseException:
            if self.conn.in_transaction:
                try:
                    cur.execute("ROLLBACK")
                except sqlite3.Error:
                    pass
            raise

    # -- reading ----------------------------------------------------------------
    def count(self) -> int:
        return self._rows("SELECT COUNT(*) FROM episodes")[0][0]

    def _fields(self) -> str:
        return f"{_FIELDS}, " + (", ".join(RECORD_COLUMNS) if self._has_record else RECORD_DEFAULTS)

    def _active(self) -> str:
        """The condition of the episodes retrieval may return (not retired)."""
        return " AND retired IS NULL" if self._has_record else ""

    def all(self, active: bool = False) -> Iterator[StoredEpisode]:
        """Every readable episode (only those not retired, if `active`),
        oldest first (an unreadable one is skipped with a warning)."""
        where = f"WHERE 1{self._active()} " if active else ""
        yield from self._readable(self._rows(f"SELECT {self._fields()} FROM episodes {where}ORDER BY id"))

    def get(self, id_: int) -> StoredEpisode | None:
        """The episode with this id, or None (StoreError when it is unreadable)."""
        rows = self._rows(f"SELECT {self._fields()} FROM episodes WHERE id=?", (id_,))
        return self._decode(*rows[0]) if rows else None

    def _readable(self, rows: list[tuple]) -> Iterator[StoredEpisode]:
        """The episodes of `rows`; one that cannot be read (a damaged or
        foreign row) is skipped with a warning, once per store and episode,
        so that one bad row does not cost the others."""
        for row in rows:
            try:
                yield self._decode(*row)
            except StoreError as exc:
                if row[0] not in self._skipped:
                    self._skipped.add(row[0])
                    log.warning("%s; skipped", exc)

    def candidates(self, fop: Any, fdg: Any) -> Iterator[StoredEpisode]:
        """Episodes whose key has the functors of (fop, fdg), most specific first."""
        fop_name, fop_arity = functor_key(fop)
        fdg_name, fdg_arity = functor_key(fdg)
        rows = self._rows(
            f"SELECT {self._fields()} FROM episodes WHERE fop_name=? AND fop_arity=? AND fdg_name=?"
            f" AND fdg_arity=?{self._active()} ORDER BY specificity DESC, id DESC",
            (fop_name, fop_arity, fdg_name, fdg_arity))
        yield from self._readable(rows)

    def of_failed_op(self, engine: Engine, fop: Any, diagnoses: set[tuple[str, int]],
                     limit: int | None = None) -> list[StoredEpisode]:
        """The episodes not retired whose failed operation unifies with `fop`
        and whose diagnosis has one of the functors `diagnoses` (name,
        arity), most specific and newest first: the candidates of a class of
        the failure taxonomy (kb.episodes.failure_classes)."""
        if not diagnoses or type(deref(fop)) is not Struct:
            return []
        fop_name, fop_arity = functor_key(fop)
        rows = self._rows(f"SELECT {self._fields()}, fdg_name, fdg_arity FROM episodes WHERE fop_name=? AND "
                          f"fop_arity=?{self._active()} ORDER BY specificity DESC, id DESC", (fop_name, fop_arity))
        rows = [r[:-2] for r in rows if (r[-2], r[-1]) in diagnoses]
        out: list[StoredEpisode] = []
        for episode in self._readable(rows):
            mark = len(engine.trail)
            try:
                if engine.unify(episode.fop, fop):
                    out.append(episode)
            finally:
                engine.undo_to(mark)
            if limit is not None and len(out) >= limit:
                break
        return out

    def matching(self, engine: Engine, fop: Any, fdg: Any, limit: int | None = None) -> list[StoredEpisode]:
        """The stored episodes whose key unifies with (fop, fdg), most specific
        and newest first (at most `limit`). The unification is only a test:
        its bindings are undone, so each episode comes back as stored. A
        failed operation or diagnosis that is not compound (a variable, a
        query's open key) is matched against every episode."""
        fop, fdg = deref(fop), deref(fdg)
        keyed = type(fop) is Struct and type(fdg) is Struct
        out: list[StoredEpisode] = []
        for episode in (self.candidates(fop, fdg) if keyed else self.all(active=True)):
            mark = len(engine.trail)
            try:
                if engine.unify(episode.fop, fop) and engine.unify(episode.fdg, fdg):
                    out.append(episode)
            finally:
                engine.undo_to(mark)
            if limit is not None and len(out) >= limit:
                break
        return out

    def retrieve(self, engine: Engine, fop: Any, fdg: Any) -> StoredEpisode | None:
        """The best match (`matching`), its key unified with (fop, fdg): the
        bindings live on the engine's trail, and the caller owns them."""
        found = self.matching(engine, fop, fdg, limit=1)
        if not found:
            return None
        engine.unify(found[0].fop, fop) and engine.unify(found[0].fdg, fdg)
        return found[0]

    def _decode(self, id_: int, text: Any, source: Any, *record: Any) -> StoredEpisode:
        where = f"{self.path}: the episode store is corrupt: episode {id_} is unreadable"
        try:
            text = text.decode("utf-8") if isinstance(text, bytes) else text
            source = source.decode("utf-8") if isinstance(source, bytes) else source
        except UnicodeDecodeError:
            raise StoreError(f"{where}: its text is not UTF-8") from None
        if not isinstance(text, str):
            raise StoreError(f"{where}: its term is not text")
        try:
            term, _ = read_term(text, source=f"{self.path}#episode{id_}", cache=True)
        except RecallError as exc:
            raise StoreError(f"{where}: {str(exc).splitlines()[0]}") from None
        term = deref(term)
        if not (type(term) is Struct and term.name == "episode" and len(term.args) == 4):
            raise StoreError(f"{where}: not an episode/4 term")
        fop, fdg, skeleton, details = term.args
        return StoredEpisode(id_, fop, fdg, skeleton, details, source if isinstance(source, str) else None,
                             Record(*record) if record else Record())
