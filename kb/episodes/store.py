"""The episode store: learned failure-recovery episodes in SQLite (the
default), or on a PostgreSQL server when the location is a postgresql://
URL (`EpisodeStore(url)` is then a kb.episodes.store_postgres store). What
every backend does -- records, merging, retrieval -- is kb.episodes.store_base;
this module is the SQLite file's side of it.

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
from pathlib import Path
from typing import Any, TypeVar
from urllib.parse import quote

from recall.kb.episodes import store_faults, store_url
from recall.kb.episodes.store_base import (
    COLUMNS,
    DEFAULT_TIMEOUT,
    RECORD_COLUMNS,
    RECORD_DEFAULTS,
    RETIRE_AFTER,
    SCHEMA_VERSION,
    NotAStore,
    Record,
    StoredEpisode,
    StoreError,
    StoreLogic,
    default_timeout,
    specificity,
)
from recall.kb.episodes.store_claims import ClaimFiles

# the names a store's users import from here, whichever backend serves them
__all__ = ["COLUMNS", "DEFAULT_TIMEOUT", "RECORD_COLUMNS", "RECORD_DEFAULTS", "RETIRE_AFTER", "SCHEMA_VERSION",
           "EpisodeStore", "NotAStore", "Record", "StoreError", "StoredEpisode", "default_store_path",
           "default_timeout", "specificity"]
T = TypeVar("T")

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
_POLL = 0.05                # SQLite's own busy wait per attempt; the loop here bounds the total
# an episode's columns, its texts as bytes: one damaged text is then one
# unreadable episode (skipped), not a failed query; then its record
_FIELDS = "id, CAST(term AS BLOB), CAST(source AS BLOB)"
_TELL_AFTER = 0.5           # a wait longer than this is said on stderr (who holds the lock)


def default_store_path() -> Path:
    """Per-user data directory: $XDG_DATA_HOME/recall, else ~/.local/share/recall."""
    base = os.environ.get("XDG_DATA_HOME") or os.path.join(os.path.expanduser("~"), ".local", "share")
    return Path(base) / "recall" / "episodes.sqlite"


def _busy(exc: sqlite3.Error) -> bool:
    return getattr(exc, "sqlite_errorcode", None) in (sqlite3.SQLITE_BUSY, sqlite3.SQLITE_LOCKED) \
        or "locked" in str(exc)


class EpisodeStore(StoreLogic):
    """One episode store file. `readonly=True` never writes (nor creates) it;
    otherwise a store that turns out not to be writable is opened for reading
    and a write says why it cannot be done."""

    fields_sql = _FIELDS

    def __new__(cls, path: Any = None, **kwargs: Any) -> EpisodeStore:
        # a postgresql:// location is the server backend (kb.episodes.store_postgres)
        if cls is EpisodeStore and store_url.is_url(path):
            from recall.kb.episodes.store_postgres import PostgresEpisodeStore
            return PostgresEpisodeStore(path, **kwargs)
        return super().__new__(cls)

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
        version = self._version()
        if version == SCHEMA_VERSION:
            return
        self.migrated_from = version or (1 if self._has_table() else None)    # None: a new store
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

    def _has_table(self) -> bool:
        assert self.conn is not None
        return bool(self.conn.execute("SELECT 1 FROM sqlite_master WHERE type='table' AND name='episodes'")
                    .fetchall())

    def schema_version(self) -> int:
        """The store's schema version as it is now (a version-0 store with
        recall's table is version 1)."""
        version = self._guarded(self._version)
        return version if version else int(self._guarded(self._has_table))

    def migrate(self) -> tuple[int, int]:
        """(from, to): a SQLite store is migrated forward by its writing
        open, in one transaction (this says from which version); a server
        store's `migrate` runs its migrations (store_postgres)."""
        if self.readonly:
            raise StoreError(f"{self.cannot_write}; not migrated")
        return (SCHEMA_VERSION if self.migrated_from is None else self.migrated_from), SCHEMA_VERSION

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
        if getattr(self, "_claim_files", None) is not None:
            self._claim_files.close()
        if self.conn is not None:
            try:
                self.conn.close()
            except sqlite3.Error:
                pass
            self.conn = None

    # -- claims on a family's demonstration (kb.episodes.store_claims) ----------
    def _try_claim(self, family: str) -> bool:
        if self.readonly:                  # learns nothing: nobody need wait for it
            return True
        if getattr(self, "_claim_files", None) is None:
            self._claim_files = ClaimFiles(self.path)
        return self._claim_files.try_claim(family)

    def _unclaim(self, family: str) -> None:
        if getattr(self, "_claim_files", None) is not None:
            self._claim_files.unclaim(family)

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