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

The schema is versioned by SQLite's `PRAGMA user_version` (SCHEMA_VERSION).
A new store gets it in the transaction that creates its table. A store
made before the version was kept (user_version 0, an `episodes` table with
recall's columns) is version 1: it is migrated in place, the first time it
is opened for writing, by setting user_version to 1 (nothing else
changes); opened for reading only it is read as it is. A store of a newer
version is refused by name. An existing file is checked through a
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

from recall.kb.episodes import store_faults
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
SCHEMA_VERSION = 1         # PRAGMA user_version of the stores this recall makes and reads
COLUMNS = {"id", "fop_name", "fop_arity", "fdg_name", "fdg_arity", "specificity", "term", "source", "created"}

DEFAULT_TIMEOUT = 10.0      # seconds to wait for a store another process has locked
_POLL = 0.05                # SQLite's own busy wait per attempt; the loop here bounds the total
# an episode's columns, its texts as bytes: one damaged text is then one
# unreadable episode (skipped), not a failed query
_FIELDS = "id, CAST(term AS BLOB), CAST(source AS BLOB)"
_TELL_AFTER = 0.5           # a wait longer than this is said on stderr (who holds the lock)

T = TypeVar("T")


class StoreError(RecallError):
    """The store cannot be opened, read or written (the message says which file and why)."""


class NotAStore(StoreError):
    """The file is a database, but not an episode store this recall can use
    (another schema, or a newer version of this one)."""


@dataclass
class StoredEpisode:
    id: int
    fop: Any
    fdg: Any
    skeleton: Any
    details: Any
    source: str | None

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
        # a new store, or one made before the version was kept (its table and
        # columns checked above): made version 1 in place, in one transaction
        with self._immediate() as cur:
            self._check_schema(allow_empty=True)
            for statement in SCHEMA.split(";"):
                if statement.strip():
                    cur.execute(statement)
            cur.execute(f"PRAGMA user_version={SCHEMA_VERSION}")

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
                return
            raise NotAStore(f"{self.path}: a SQLite database, but not an episode store "
                             f"(no episodes table)")
        columns = {r[1] for r in self.conn.execute("PRAGMA table_info(episodes)")}
        if not COLUMNS <= columns:
            raise NotAStore(f"{self.path}: not an episode store: the episodes table lacks "
                             f"{', '.join(sorted(COLUMNS - columns))}")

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
        """Store the episodes in one transaction (all or none); returns their ids."""
        if self.readonly:
            raise StoreError(f"{self.cannot_write}; nothing was stored")
        rows = []
        for fop, fdg, skeleton, details, source in episodes:
            term = Struct("episode", (fop, fdg, skeleton, details))
            text = Writer(True).text(term)
            fop_name, fop_arity = functor_key(fop)
            fdg_name, fdg_arity = functor_key(fdg)
            rows.append((fop_name, fop_arity, fdg_name, fdg_arity,
                         specificity(fop) + specificity(fdg), text, source, time.time()))
        try:
            return self._guarded(lambda: self._insert(rows))
        except StoreError as exc:
            raise StoreError(f"{exc}; nothing was stored" if "nothing was stored" not in str(exc)
                             else str(exc)) from None

    def _insert(self, rows: list[tuple]) -> list[int]:
        assert self.conn is not None
        ids = []
        with self._immediate() as cur:
            for row in rows:
                cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity,"
                            " term, source, created) VALUES (?,?,?,?,?,?,?,?)", row)
                ids.append(cur.lastrowid)
        return ids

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

    def all(self) -> Iterator[StoredEpisode]:
        """Every readable episode, oldest first (an unreadable one is skipped
        with a warning)."""
        yield from self._readable(self._rows(f"SELECT {_FIELDS} FROM episodes ORDER BY id"))

    def get(self, id_: int) -> StoredEpisode | None:
        """The episode with this id, or None (StoreError when it is unreadable)."""
        rows = self._rows(f"SELECT {_FIELDS} FROM episodes WHERE id=?", (id_,))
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
            f"SELECT {_FIELDS} FROM episodes WHERE fop_name=? AND fop_arity=? AND fdg_name=?"
            " AND fdg_arity=? ORDER BY specificity DESC, id DESC",
            (fop_name, fop_arity, fdg_name, fdg_arity))
        yield from self._readable(rows)

    def matching(self, engine: Engine, fop: Any, fdg: Any, limit: int | None = None) -> list[StoredEpisode]:
        """The stored episodes whose key unifies with (fop, fdg), most specific
        and newest first (at most `limit`). The unification is only a test:
        its bindings are undone, so each episode comes back as stored. A
        failed operation or diagnosis that is not compound (a variable, a
        query's open key) is matched against every episode."""
        fop, fdg = deref(fop), deref(fdg)
        keyed = type(fop) is Struct and type(fdg) is Struct
        out: list[StoredEpisode] = []
        for episode in (self.candidates(fop, fdg) if keyed else self.all()):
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

    def _decode(self, id_: int, text: Any, source: Any) -> StoredEpisode:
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
        return StoredEpisode(id_, fop, fdg, skeleton, details, source if isinstance(source, str) else None)
