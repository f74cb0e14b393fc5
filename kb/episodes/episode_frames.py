"""Stored episodes as frames, `episode_ID` (ID its store id), for the top
level, `recall query` and `recall episodes show`.

    Frame: episode_3 {
    isa: failure_recovery_episode
    failed_operation: assemble(A,B,C,D,E,F,G)
    diagnosis: defective_assembly(H,I,F,G)
    diagnosis_class: defective_assembly
    skeleton: [...]
    ...
    }

A frame's slot values are separate terms, but an episode's key and
skeleton share variables: every value of one frame is printed with the
same names (A, B, ... in order of first appearance in the episode), so the
same letter is the same variable across slots. The record's slots are
those of store.Record; times are UTC (`never` when the episode was not used).
The frames are a view: made from the store when asked, never written back.
"""
from __future__ import annotations

import time
from typing import Any

from recall.kb.episodes.failure_classes import taxonomy
from recall.kb.episodes.learning import episode_from_stored
from recall.kb.episodes.recovery import skeleton_length
from recall.kb.episodes.store import StoredEpisode
from recall.lang import Engine
from recall.lang.frames import frame_store
from recall.lang.terms import Atom, Struct, Var, variables_of
from recall.lang.writer import Writer

CLASS = "failure_recovery_episode"     # the class frame (kb/failure_taxonomy.kb)


def frame_name(eid: int) -> str:
    return f"episode_{eid}"


def names_of(stored: StoredEpisode) -> dict[int, str]:
    """id(variable) -> A, B, ..., Z, A1, ... in order of first appearance."""
    whole = Struct("e", (stored.fop, stored.fdg, stored.skeleton, stored.details))
    names: dict[int, str] = {}
    for k, v in enumerate(variables_of(whole)):
        letter = chr(ord("A") + k % 26)
        names[id(v)] = letter if k < 26 else f"{letter}{k // 26}"
    return names


def utc(t: float | None) -> str:
    return "never" if t is None else time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))


def frame_slots(engine: Engine | None, stored: StoredEpisode) -> list[tuple[str, Any]]:
    """The slots of the episode's frame, in the order shown."""
    r = stored.record
    leaf = taxonomy(engine).leaf(stored.fdg) if engine is not None else None
    out: list[tuple[str, Any]] = [("isa", Atom(CLASS)), ("id", stored.id), ("failed_operation", stored.fop),
                                  ("diagnosis", stored.fdg)]
    if leaf is not None:
        out.append(("diagnosis_class", Atom(leaf)))
    episode = episode_from_stored(stored.fop, stored.fdg, stored.skeleton, stored.details)
    out += [("skeleton", stored.skeleton), ("skeleton_length", skeleton_length(episode))]
    if stored.source is not None:
        out.append(("source", Atom(stored.source)))
    out += [("learned", r.learned), ("retrieved", r.retrieved), ("worked", r.worked),
            ("failed_in_row", r.failed_in_row), ("last_used", Atom(utc(r.last_used))),
            ("status", Atom("retired" if r.retired is not None else "active"))]
    return out


def add_frame(engine: Engine, stored: StoredEpisode) -> str:
    """Make (or remake) the frame of one stored episode; returns its name."""
    fs = frame_store(engine)
    name = frame_name(stored.id)
    fs.delete_frame(name)
    by_id = names_of(stored)
    whole = Struct("e", (stored.fop, stored.fdg, stored.skeleton, stored.details))
    names: dict[str, Var] = {by_id[id(v)]: v for v in variables_of(whole)}
    fs.new_frame(name)
    for slot, value in frame_slots(engine, stored):
        fs.new_slot(name, slot, value, names)
    return name


def add_frames(engine: Engine, store: Any) -> int:
    """The frames of every episode of `store` (an open EpisodeStore); how many."""
    n = 0
    for stored in store.all():
        add_frame(engine, stored)
        n += 1
    return n


def frame_text(engine: Engine, stored: StoredEpisode) -> str:
    """show_frame's text of the episode's frame."""
    return frame_store(engine).show(add_frame(engine, stored))


def key_texts(stored: StoredEpisode) -> tuple[str, str]:
    """The failed operation and the diagnosis as text, named as in the frame."""
    w = Writer(True, var_names=names_of(stored))
    return w.text(stored.fop), w.text(stored.fdg)
