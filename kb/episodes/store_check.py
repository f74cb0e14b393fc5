"""Is every learned episode in a store exactly once? The check a fleet run
ends with (and a test of concurrent learning).

  canonical(e)   the episode's term with its variables named by first
                 occurrence (V1, V2, ...): two episodes equal up to a
                 renaming have one canonical text
  check_store    the episodes counted, the canonical texts that occur more
                 than once, the pairs of one family that merging should
                 have made one (memory.relation: the same, or one subsumes
                 the other), and the database's own integrity check
                 (SQLite's PRAGMA integrity_check; on PostgreSQL the server
                 guarantees it, and the check is the counts)
"""
from __future__ import annotations

from collections import Counter
from typing import Any

from recall.kb.episodes import memory
from recall.lang.terms import functor_key, variables_of
from recall.lang.writer import Writer


def canonical(fop: Any, fdg: Any, skeleton: Any, details: Any) -> str:
    term = memory.comparable(fop, fdg, skeleton, details)
    names = {id(v): f"V{i}" for i, v in enumerate(variables_of(term), 1)}
    return Writer(True, var_names=names).text(term)


def check_store(store: Any) -> dict[str, Any]:
    """The store's integrity as JSON (see the module's docstring)."""
    episodes = list(store.all())
    texts = Counter(canonical(e.fop, e.fdg, e.skeleton, e.details) for e in episodes)
    families: dict[tuple, list[Any]] = {}
    for e in episodes:
        families.setdefault((functor_key(e.fop), functor_key(e.fdg)), []).append(e)
    overlapping = []
    for members in families.values():
        terms = [(e.id, memory.comparable(e.fop, e.fdg, e.skeleton, e.details)) for e in members]
        for i, (a, x) in enumerate(terms):
            overlapping += [[a, b] for b, y in terms[i + 1:] if memory.relation(x, y) is not None]
    integrity = "ok"
    conn = getattr(store, "conn", None)
    if conn is not None and type(store).__name__ == "EpisodeStore":
        integrity = str(conn.execute("PRAGMA integrity_check").fetchone()[0])
    rows = store.count()
    return {"episodes": rows, "readable": len(episodes), "distinct": len(texts),
            "duplicates": sorted(t for t, n in texts.items() if n > 1), "overlapping": overlapping,
            "integrity": integrity,
            "unique": rows == len(episodes) == len(texts) and not overlapping and integrity == "ok",
            "learned": sum(e.record.learned for e in episodes)}



