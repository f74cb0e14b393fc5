"""What every episode store does, whichever database holds it: the
episodes, their records, merging (kb.episodes.memory), retirement and
retrieval by unification, written as SQL that SQLite and PostgreSQL both
read. A backend (kb.episodes.store: SQLite; kb.episodes.store_postgres:
PostgreSQL) gives the connection: `_guarded` (run a statement or a
transaction, its failures as StoreError), `_rows`, `_immediate` (one write
transaction, whose cursor takes `?` placeholders and gives `lastrowid`),
`_lock_family` (what serializes learners of one family), `close`,
`schema_version` and `migrate`. The module docstring of kb.episodes.store
says the rules.
"""
from __future__ import annotations

import contextlib
import logging
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

from recall.kb.episodes import memory
from recall.kb.episodes.settings import seconds_from_env
from recall.kb.episodes.store_claims import Claims
from recall.lang import Engine, RecallError, read_term
from recall.lang.parse_cache import read_cached
from recall.lang.terms import Struct, Var, deref, functor_key
from recall.lang.writer import Writer

log = logging.getLogger(__name__)

SCHEMA_VERSION = 2         # PRAGMA user_version of the stores this recall makes and reads
COLUMNS = {"id", "fop_name", "fop_arity", "fdg_name", "fdg_arity", "specificity", "term", "source", "created"}
RECORD_COLUMNS = ("learned", "retrieved", "worked", "failed_in_row", "last_used", "retired")
RECORD_DEFAULTS = "1, 0, 0, 0, NULL, NULL"   # the record of an episode of a version-1 store read as it is
RETIRE_AFTER = 3           # failures in a row that retire an episode

DEFAULT_TIMEOUT = 10.0      # seconds to wait for a store another process has locked
POLL_SECONDS = 0.5          # how often a polled store is read while a supervisor waits for another's episode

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


def default_timeout() -> float:
    """$RECALL_STORE_TIMEOUT (seconds) or DEFAULT_TIMEOUT."""
    return seconds_from_env("RECALL_STORE_TIMEOUT", DEFAULT_TIMEOUT)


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


class StoreLogic(Claims):
    """The backend-independent part of an episode store (see the module's
    docstring); claims on a family's demonstration: kb.episodes.store_claims."""

    path: Any
    timeout: float
    readonly: bool
    cannot_write: str
    _skipped: set[int]
    _has_record: bool
    migrated_from: int | None = None        # the version a writing open migrated forward from
    fields_sql = "id, term, source"         # an episode's columns before its record

    def _guarded(self, operation: Callable[[], T]) -> T:
        raise NotImplementedError

    def _rows(self, sql: str, params: tuple = ()) -> list[tuple]:
        raise NotImplementedError

    def _immediate(self) -> Any:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def location(self) -> str:
        """The store as it may be printed (a server URL without its password)."""
        return str(self.path)


    def __enter__(self) -> StoreLogic:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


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
        def write(cur: Any) -> list[tuple[int, str | None]]:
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

        def write(cur: Any) -> list[int]:
            retired = []
            for eid in dict.fromkeys(tried):
                ok = eid == worked
                cur.execute("UPDATE episodes SET retrieved = retrieved + 1, worked = worked + ?, "
                            "failed_in_row = CASE WHEN ? = 1 THEN 0 ELSE failed_in_row + 1 END, last_used = ? "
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

    def _write(self, operation: Callable[[Any], T]) -> T:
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

    def _lock_family(self, cur: Any, row: tuple) -> None:
        """Concurrent learners of one family are serialized before the merge
        reads the family's episodes. In SQLite the write transaction is
        already the lock (BEGIN IMMEDIATE: one writer at a time), so the
        second learner's merge sees the first one's episode; a server
        backend takes a lock of its own here."""

    def _insert(self, cur: Any, row: tuple, record: Record | None = None) -> int:
        cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity,"
                    " term, source, created) VALUES (?,?,?,?,?,?,?,?)", row)
        eid = cur.lastrowid
        if record is not None and self._has_record:
            cur.execute(f"UPDATE episodes SET {', '.join(c + ' = ?' for c in RECORD_COLUMNS)} WHERE id = ?",
                        (record.learned, record.retrieved, record.worked, record.failed_in_row,
                         record.last_used, record.retired, eid))
        return eid

    def _merge(self, cur: Any, row: tuple, episode: tuple, learned: bool,
               record: Record | None = None) -> tuple[int, str | None]:
        """Insert `row`, or merge it with the stored episodes of its functors
        that it is equivalent to (memory.relation), inside the caller's transaction."""
        self._lock_family(cur, row)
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

    def count(self) -> int:
        return self._rows("SELECT COUNT(*) FROM episodes")[0][0]

    # -- another cell's episode, while this one waits -----------------------------
    def family_mark(self, fop: Any, fdg: Any) -> dict[int, int]:
        """What the store holds of (fop, fdg)'s family now (the failed
        operation's and the diagnosis' name/arity, the key retrieval reads):
        each episode's id and how often it was learned, retired ones
        included -- so that an episode stored, or learned again, after the
        mark shows against it (`wait_for_family`)."""
        fop_name, fop_arity = functor_key(fop)
        fdg_name, fdg_arity = functor_key(fdg)
        learned = "learned" if self._has_record else "1"
        rows = self._rows(f"SELECT id, {learned} FROM episodes WHERE fop_name=? AND fop_arity=? AND fdg_name=? "
                          "AND fdg_arity=?", (fop_name, fop_arity, fdg_name, fdg_arity))
        return {int(i): int(n) for i, n in rows}

    def listen(self) -> None:
        """Be told of episodes others store from now on: nothing to do for a
        store that is polled (SQLite); a server store subscribes."""

    def wait_for_family(self, fop: Any, fdg: Any, timeout: float, since: dict[int, int] | None = None) -> int | None:
        """The id of an episode of (fop, fdg)'s family stored or learned
        again after `since` (a `family_mark`; None: after this call began),
        waiting up to `timeout` seconds for one (0: only look); None when
        none came. This backend reads the family's mark every POLL_SECONDS
        (a server store is told instead: store_postgres)."""
        since = self.family_mark(fop, fdg) if since is None else since
        deadline = time.monotonic() + timeout
        with self.looking(timeout <= 0):
            while True:
                found = grown_since(self.family_mark(fop, fdg), since)
                left = deadline - time.monotonic()
                if found is not None or left <= 0:
                    return found
                time.sleep(min(POLL_SECONDS, left))

    @contextlib.contextmanager
    def looking(self, only_look: bool = True) -> Iterator[None]:
        """While `only_look`, a locked or lost store is not waited for: the
        first failure is the StoreError (a look from a prompt must not freeze it)."""
        if not only_look:
            yield
            return
        kept, self.timeout = self.timeout, 0.0
        try:
            yield
        finally:
            self.timeout = kept

    def _fields(self) -> str:
        return f"{self.fields_sql}, " + (", ".join(RECORD_COLUMNS) if self._has_record else RECORD_DEFAULTS)

    def _active(self) -> str:
        """The condition of the episodes retrieval may return (not retired)."""
        return " AND retired IS NULL" if self._has_record else ""

    def all(self, active: bool = False) -> Iterator[StoredEpisode]:
        """Every readable episode (only those not retired, if `active`),
        oldest first (an unreadable one is skipped with a warning)."""
        where = f"WHERE TRUE{self._active()} " if active else ""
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
        return _unifying(engine, self._readable(rows), lambda e: ((e.fop, fop),), limit)

    def matching(self, engine: Engine, fop: Any, fdg: Any, limit: int | None = None) -> list[StoredEpisode]:
        """The stored episodes whose key unifies with (fop, fdg), most specific
        and newest first (at most `limit`). The unification is only a test:
        its bindings are undone, so each episode comes back as stored. A
        failed operation or diagnosis that is not compound (a variable, a
        query's open key) is matched against every episode."""
        fop, fdg = deref(fop), deref(fdg)
        keyed = type(fop) is Struct and type(fdg) is Struct
        return _unifying(engine, self.candidates(fop, fdg) if keyed else self.all(active=True),
                         lambda e: ((e.fop, fop), (e.fdg, fdg)), limit)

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
            term, _ = read_term(text, source=f"{self.path}#episode{id_}", read=read_cached)
        except RecallError as exc:
            raise StoreError(f"{where}: {str(exc).splitlines()[0]}") from None
        term = deref(term)
        if not (type(term) is Struct and term.name == "episode" and len(term.args) == 4):
            raise StoreError(f"{where}: not an episode/4 term")
        fop, fdg, skeleton, details = term.args
        return StoredEpisode(id_, fop, fdg, skeleton, details, source if isinstance(source, str) else None,
                             Record(*record) if record else Record())


def grown_since(now: dict[int, int], since: dict[int, int]) -> int | None:
    """The newest episode of a family's mark `now` that is not in `since`
    or was learned more often since then; None when there is none."""
    grown = [eid for eid, learned in now.items() if learned > since.get(eid, 0)]
    return max(grown) if grown else None


def _unifying(engine: Engine, episodes: Iterable[StoredEpisode],
              pairs: Callable[[StoredEpisode], tuple[tuple[Any, Any], ...]],
              limit: int | None) -> list[StoredEpisode]:
    """The episodes (at most `limit`, in order) each of whose pairs unify; the
    unification is only a test, undone, so each comes back as stored."""
    out: list[StoredEpisode] = []
    for episode in episodes:
        mark = len(engine.trail)
        try:
            if all(engine.unify(a, b) for a, b in pairs(episode)):
                out.append(episode)
        finally:
            engine.undo_to(mark)
        if limit is not None and len(out) >= limit:
            break
    return out
