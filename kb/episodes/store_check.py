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
  whole          an episode read back is all there: its term parses, its
                 keys are compound, its skeleton a proper list of
                 [step-or-steps, features] pairs, its details details/3
                 of proper lists (a write cut short would leave less)
  check_learned  after a run with faults (a server restarted): every
                 episode the cells were told is stored (the id `learn`
                 returned, and the episode's text) is in the store, as it
                 is or merged into one that covers it (a later learn of its
                 family may replace it by a more general episode); every
                 stored episode reads back whole; and, for a store empty
                 before the run, the learns the records count add up to
                 the learns that returned ("doubled": those beyond, a
                 COMMIT lost in flight and retried counts its learn twice)
                 and no stored episode is one no cell was told of
                 ("untold": a COMMIT lost in flight whose retry gave up --
                 stored, though the cell was told nothing was)
"""
from __future__ import annotations

from collections import Counter
from typing import Any

from recall.kb.episodes import memory
from recall.lang.terms import Struct, deref, functor_key, to_list, variables_of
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


def whole(skeleton: Any, details: Any, fop: Any, fdg: Any) -> bool:
    """The episode is all there (see the module's docstring)."""
    if not all(type(deref(k)) is Struct for k in (fop, fdg)):
        return False
    entries = to_list(skeleton)
    if entries is None:
        return False
    for entry in entries:
        pair = to_list(entry)
        if pair is None or len(pair) != 2 or to_list(pair[1]) is None:
            return False
    d = deref(details)
    return type(d) is Struct and d.name == "details" and len(d.args) == 3 and \
        all(to_list(a) is not None for a in d.args)


def check_learned(store: Any, learned: list[tuple[int, str]]) -> dict[str, Any]:
    """What became of the episodes the cells were told are stored: `learned`
    holds each learn's (id returned, the episode's text as written); see the
    module's docstring. `ok` when none is lost and every stored one is whole."""
    from recall.lang import read_term
    episodes = list(store.all())
    rows = store.count()
    by_id = {e.id: e for e in episodes}
    broken = [e.id for e in episodes if not whole(e.skeleton, e.details, e.fop, e.fdg)]
    as_is, covered, lost = 0, 0, []
    for eid, text in learned:
        if eid in by_id:
            as_is += 1
            continue
        fop, fdg, skeleton, details = deref(read_term(text)[0]).args
        mine = memory.comparable(fop, fdg, skeleton, details)
        family = (functor_key(fop), functor_key(fdg))
        if any(memory.relation(memory.comparable(e.fop, e.fdg, e.skeleton, e.details), mine) in ("same", "general")
               for e in episodes if (functor_key(e.fop), functor_key(e.fdg)) == family):
            covered += 1
        else:
            lost.append(eid)
    counted = sum(e.record.learned for e in episodes)
    told = {eid for eid, _ in learned}
    return {"told_stored": len(learned), "present": as_is, "covered": covered, "lost": lost,
            "untold": sorted(e.id for e in episodes if e.id not in told),
            "episodes": rows, "unreadable": rows - len(episodes), "not_whole": broken,
            "learned_counted": counted, "doubled": counted - len(learned),
            "ok": not lost and not broken and rows == len(episodes)}
