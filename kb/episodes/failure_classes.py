"""The failure taxonomy as retrieval reads it (kb/failure_taxonomy.kb).

Retrieval is by the key first (store.EpisodeStore.matching). When no stored
episode's key unifies with a failure, the taxonomy offers the next nearest:
the episodes of the same failed operation whose diagnoses are leaves under
the failure's nearest class (its siblings), then under the class above, and
so on -- never the root, under which every failure lies. The knowledge is
the kb's (frames and failure_class_chain/2); this module reads it once per
engine into plain tables, so a failure costs dictionary look-ups.
"""
from __future__ import annotations

import weakref
from typing import Any

from recall.lang import Engine
from recall.lang.terms import Atom, Struct, Var, deref, functor_key, resolve, to_list

ROOT = "failure"
UNKNOWN = "unknown_failure"   # the diagnoser's class of a failure it cannot explain

_TAXONOMIES: weakref.WeakKeyDictionary[Engine, FailureTaxonomy] = weakref.WeakKeyDictionary()


class FailureTaxonomy:
    """Leaves by diagnosis functor, each leaf's classes nearest first, and
    the diagnosis functors under each class."""

    def __init__(self, engine: Engine) -> None:
        self.leaf_of_functor: dict[tuple[str, int], str] = {}
        self.chain: dict[str, list[str]] = {}
        self.below: dict[str, set[tuple[str, int]]] = {}
        self.unknown: list[str] = []        # the classes of a failure no diagnosis explains
        if ("failure_class_chain", 2) not in engine.preds:
            return
        leaf, template, chain = Var(), Var(), Var()
        goal = Struct(",", (Struct("get_local_value", (leaf, Atom("diagnosis"), template)),
                            Struct("failure_class_chain", (leaf, chain))))
        for _ in engine.run(goal):
            name, t = deref(leaf), resolve(template)
            classes = [deref(c).name for c in to_list(resolve(chain)) or [] if type(deref(c)) is Atom]
            if type(name) is not Atom or type(t) not in (Struct, Atom) or not classes:
                continue
            key = functor_key(t)
            self.leaf_of_functor.setdefault(key, name.name)
            self.chain.setdefault(name.name, classes)
            for c in classes:
                self.below.setdefault(c, set()).add(key)
        for _ in engine.run(Struct("failure_class_chain", (Atom(UNKNOWN), chain))):
            self.unknown = [deref(c).name for c in to_list(resolve(chain)) or [] if type(deref(c)) is Atom]
            break

    def leaf(self, diagnosis: Any) -> str | None:
        """The leaf frame of a diagnosis term, or None when the taxonomy has none."""
        d = deref(diagnosis)
        return self.leaf_of_functor.get(functor_key(d)) if type(d) in (Struct, Atom) else None

    def classes(self, diagnosis: Any) -> list[str]:
        """The leaf of the diagnosis and its classes, nearest first (to the root)."""
        leaf = self.leaf(diagnosis)
        return list(self.chain.get(leaf, [])) if leaf else []

    def nearest(self, diagnosis: Any) -> list[tuple[str, set[tuple[str, int]]]]:
        """(class, the diagnosis functors first reached at it) for each class
        above the diagnosis' leaf, nearest first, the root left out; the
        diagnosis' own functor is never among them."""
        chain = self.classes(diagnosis)
        seen = {functor_key(deref(diagnosis))} if chain else set()
        out = []
        for c in chain[1:]:
            if c == ROOT:
                break
            new = self.below.get(c, set()) - seen
            seen |= new
            if new:
                out.append((c, new))
        return out


def taxonomy(engine: Engine) -> FailureTaxonomy:
    """The engine's failure taxonomy, read once."""
    found = _TAXONOMIES.get(engine)
    if found is None:
        found = _TAXONOMIES[engine] = FailureTaxonomy(engine)
    return found


def taxonomy_candidates(engine: Engine, store: Any, failed_op: Any, diagnosis: Any,
                        limit: int) -> list[tuple[str, Any]]:
    """(class, stored episode) of the nearest classes' episodes for the
    failure, most specific class first, at most `limit`."""
    of_failed_op = getattr(store, "of_failed_op", None)
    if of_failed_op is None:
        return []
    out: list[tuple[str, Any]] = []
    for cls, functors in taxonomy(engine).nearest(diagnosis):
        for found in of_failed_op(engine, failed_op, functors, limit=limit - len(out)):
            out.append((cls, found))
        if len(out) >= limit:
            break
    return out
