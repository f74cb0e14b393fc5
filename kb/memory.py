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
"""
from __future__ import annotations

import os
import sqlite3
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recall.lang import Engine, read_term
from recall.lang.terms import Struct, Var, deref
from recall.lang.writer import Writer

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


class StoreError(Exception):
    """The store cannot be opened or read (message says which file and why)."""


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


def _functor(t: Any) -> tuple[str, int]:
    t = deref(t)
    if type(t) is Struct:
        return t.name, len(t.args)
    return getattr(t, "name", str(t)), 0


class EpisodeStore:
    def __init__(self, path: str | os.PathLike | None = None) -> None:
        self.path = Path(path) if path is not None else default_store_path()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self.conn = sqlite3.connect(str(self.path), timeout=30.0, isolation_level=None)
            self.conn.execute("PRAGMA journal_mode=WAL")
            self.conn.execute("PRAGMA synchronous=NORMAL")
            self.conn.executescript(SCHEMA)
        except (sqlite3.Error, OSError) as exc:
            raise StoreError(f"{self.path}: cannot open the episode store: {exc}") from None

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # -- writing ----------------------------------------------------------------
    def add(self, fop: Any, fdg: Any, skeleton: Any, details: Any, source: str | None = None) -> int:
        """Store one episode in one transaction; returns its id."""
        return self.add_many([(fop, fdg, skeleton, details, source)])[0]

    def add_many(self, episodes: list[tuple[Any, Any, Any, Any, str | None]]) -> list[int]:
        rows = []
        for fop, fdg, skeleton, details, source in episodes:
            term = Struct("episode", (fop, fdg, skeleton, details))
            text = Writer(True).text(term)
            fop_name, fop_arity = _functor(fop)
            fdg_name, fdg_arity = _functor(fdg)
            rows.append((fop_name, fop_arity, fdg_name, fdg_arity,
                         specificity(fop) + specificity(fdg), text, source, time.time()))
        ids = []
        cur = self.conn.cursor()
        try:
            cur.execute("BEGIN IMMEDIATE")
            for row in rows:
                cur.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity,"
                            " term, source, created) VALUES (?,?,?,?,?,?,?,?)", row)
                ids.append(cur.lastrowid)
            cur.execute("COMMIT")
        except BaseException:
            if self.conn.in_transaction:
                cur.execute("ROLLBACK")
            raise
        return ids

    # -- reading ----------------------------------------------------------------
    def count(self) -> int:
        return self.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]

    def all(self) -> Iterator[StoredEpisode]:
        for row in self.conn.execute("SELECT id, term, source FROM episodes ORDER BY id"):
            yield self._decode(*row)

    def candidates(self, fop: Any, fdg: Any) -> Iterator[StoredEpisode]:
        """Episodes whose key has the functors of (fop, fdg), most specific first."""
        fop_name, fop_arity = _functor(fop)
        fdg_name, fdg_arity = _functor(fdg)
        rows = self.conn.execute(
            "SELECT id, term, source FROM episodes WHERE fop_name=? AND fop_arity=? AND fdg_name=?"
            " AND fdg_arity=? ORDER BY specificity DESC, id DESC",
            (fop_name, fop_arity, fdg_name, fdg_arity))
        for row in rows:
            yield self._decode(*row)

    def retrieve(self, engine: Engine, fop: Any, fdg: Any) -> StoredEpisode | None:
        """The most specific stored episode whose key unifies with (fop, fdg),
        returned with its variables bound by that unification (bindings live
        on the engine's trail: the caller owns them)."""
        for episode in self.candidates(fop, fdg):
            mark = len(engine.trail)
            if engine.unify(episode.fop, fop) and engine.unify(episode.fdg, fdg):
                return episode
            engine.undo_to(mark)
        return None

    def _decode(self, id_: int, text: str, source: str | None) -> StoredEpisode:
        try:
            term, _ = read_term(text, source=f"{self.path}#episode{id_}")
        except Exception as exc:
            raise StoreError(f"{self.path}: episode {id_} is unreadable: {exc}") from None
        fop, fdg, skeleton, details = deref(term).args
        return StoredEpisode(id_, fop, fdg, skeleton, details, source)
