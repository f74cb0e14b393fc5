"""Planning states: sets of ground fluent facts the engine reads as its
fluent overlay, and their canonical signatures.

A `State` is immutable: a frozenset of ground terms (`Struct`/`Atom`) plus a
first-argument index built on demand, which is what `Engine` calls through
`match(goal)` for every fluent goal (the hot path of precondition proofs).
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

from recall.lang.terms import Atom, Struct, Var

_EMPTY: tuple = ()


def fact_key(t: Any) -> tuple[str, int]:
    if type(t) is Struct:
        return (t.name, len(t.args))
    return (t.name, 0)


class State:
    __slots__ = ("facts", "_index", "_sig", "_hash")

    def __init__(self, facts: Iterable[Any]) -> None:
        self.facts: frozenset = facts if isinstance(facts, frozenset) else frozenset(facts)
        self._index: dict | None = None
        self._sig: Any = None

    # -- the engine's fluent overlay --------------------------------------------
    def _build(self) -> dict:
        index: dict[tuple[str, int], tuple[list, dict]] = {}
        for f in self.facts:
            if type(f) is Struct:
                entry = index.get((f.name, len(f.args)))
                if entry is None:
                    entry = index[(f.name, len(f.args))] = ([], {})
                entry[0].append(f)
                first = f.args[0]
                bucket = entry[1].get(first)
                if bucket is None:
                    entry[1][first] = [f]
                else:
                    bucket.append(f)
            else:
                entry = index.get((f.name, 0))
                if entry is None:
                    entry = index[(f.name, 0)] = ([], {})
                entry[0].append(f)
        self._index = index
        return index

    def match(self, goal: Any) -> Iterable[Any]:
        index = self._index
        if index is None:
            index = self._build()
        if type(goal) is Struct:
            entry = index.get((goal.name, len(goal.args)))
            if entry is None:
                return _EMPTY
            first = goal.args[0]
            while type(first) is Var:
                r = first.ref
                if r is None:
                    return entry[0]
                first = r
            if type(first) is Struct:
                return entry[0]
            return entry[1].get(first, _EMPTY)
        entry = index.get((goal.name, 0))
        return entry[0] if entry else _EMPTY

    # -- set operations ---------------------------------------------------------
    def apply(self, delete: Iterable[Any], add: Iterable[Any]) -> State:
        return State((self.facts - frozenset(delete)) | frozenset(add))

    def __contains__(self, fact: Any) -> bool:
        return fact in self.facts

    def __iter__(self) -> Iterator[Any]:
        return iter(self.facts)

    def __len__(self) -> int:
        return len(self.facts)

    def sorted_facts(self) -> list[Any]:
        from recall.lang import writeq
        return sorted(self.facts, key=writeq)

    def __repr__(self) -> str:
        from recall.lang import writeq
        return "State([" + ", ".join(writeq(f) for f in self.sorted_facts()) + "])"


class Canonicalizer:
    """The canonical signature of states under the kb's equivalence knowledge.

    `positions` maps a fluent (name, arity) to the argument positions that hold
    an interchangeable entity (kb: interchangeable/1 types in fluent/1
    declarations). An entity's description is the set of facts that mention it,
    with the entity replaced by a placeholder; entities with equal descriptions
    are interchangeable, so every fact is rewritten with each entity replaced
    by (the interned id of) its description, and the signature is the
    resulting multiset. This is planning.kb's state_signature/2, in Python.
    """

    def __init__(self, positions: dict[tuple[str, int], tuple[int, ...]]) -> None:
        self.positions = positions
        self._ids: dict[tuple, int] = {}

    def entities(self, state: State) -> set[Any]:
        out: set[Any] = set()
        pos = self.positions
        for f in state.facts:
            if type(f) is Struct:
                ps = pos.get((f.name, len(f.args)))
                if ps:
                    for i in ps:
                        out.add(f.args[i])
        return out

    def signature(self, state: State) -> Any:
        sig = state._sig
        if sig is not None:
            return sig
        ents = self.entities(state)
        if not ents:
            sig = state._sig = state.facts
            return sig
        desc: dict[Any, list] = {e: [] for e in ents}
        plain: list[Any] = []
        mentioning: list[tuple[Any, tuple]] = []
        for f in state.facts:
            if type(f) is not Struct:
                plain.append(f)
                continue
            args = f.args
            hit = None
            for a in args:
                if a in desc:
                    hit = True
                    break
            if hit is None:
                plain.append(f)
                continue
            for a in set(x for x in args if x in desc):
                desc[a].append((f.name,) + tuple("$self" if x is a else _name(x) for x in args))
            mentioning.append((f.name, args))
        ids = self._ids
        canon: dict[Any, int] = {}
        for e, d in desc.items():
            key = tuple(sorted(d))
            i = ids.get(key)
            if i is None:
                i = ids[key] = len(ids)
            canon[e] = i
        counts: dict[tuple, int] = {}
        for name, args in mentioning:
            k = (name,) + tuple(("#", canon[x]) if x in canon else _name(x) for x in args)
            counts[k] = counts.get(k, 0) + 1
        sig = state._sig = (frozenset(plain), frozenset(counts.items()))
        return sig


def _name(x: Any) -> Any:
    if type(x) is Atom:
        return x.name
    if type(x) is Struct:
        from recall.lang import writeq
        return writeq(x)
    return x
