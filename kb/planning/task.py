"""The ground task the searches run on: ground operations over compact states.

A state is a Python int, one bit per ground fact the problem can reach
(interned ids, kb.planning.grounding computes them). An operation's precondition is a
positive mask, a negative mask, "nogood" masks (sets of facts that must not
hold together) and, rarely, a general formula; its effects are a delete and
an add mask. Successors are indexed by precondition: each operation is filed
under the one positive fact of its precondition that the fewest operations
share, so a state offers only the operations filed under its own facts, each
checked with a few mask tests. Signatures (the canonical form of a state
under the kb's interchangeable objects, kb/state.py's Canonicalizer) are
precomputed per fact.
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

from recall.kb.operators import Operator
from recall.kb.state import State
from recall.lang import RecallError, writeq
from recall.lang.terms import Atom, Struct

NEW = "$new"
FRESH_PREFIX = "obj_"
_FRESH_RE = re.compile(r"^obj_(\d+)$")


class GroundingError(RecallError):
    """An operator frame whose conditions cannot be grounded, or a fact no state can reach (message says which)."""


def next_fresh(facts: Iterable[Any]) -> int:
    """1 + the highest N of the obj_N names in the facts."""
    top = 0
    for f in facts:
        if type(f) is Struct:
            for a in f.args:
                if type(a) is Atom:
                    m = _FRESH_RE.match(a.name)
                    if m:
                        top = max(top, int(m.group(1)))
    return top + 1


# ---------------------------------------------------------------------------
# ground formulas: True, False, an int (fact id), ("and", parts), ("or", parts), ("not", f)

def _junction(op: str, unit: bool, parts: list[Any]) -> Any:
    """`and` (unit True) or `or` (unit False) of parts: nested ones of the
    same kind flattened, the unit dropped, the other constant absorbing."""
    out = []
    for p in parts:
        if p is (not unit):
            return not unit
        if p is unit:
            continue
        if type(p) is tuple and p[0] == op:
            out.extend(p[1])
        else:
            out.append(p)
    if not out:
        return unit
    return out[0] if len(out) == 1 else (op, tuple(out))


def _and(parts: list[Any]) -> Any:
    return _junction("and", True, parts)


def _or(parts: list[Any]) -> Any:
    return _junction("or", False, parts)


def _not(p: Any) -> Any:
    if p is True:
        return False
    if p is False:
        return True
    if type(p) is tuple and p[0] == "not":
        return p[1]
    return ("not", p)


def evaluate(f: Any, bits: int) -> bool:
    """A ground formula in a state."""
    if f is True or f is False:
        return f
    if type(f) is int:
        return bool(bits >> f & 1)
    tag, body = f
    if tag == "not":
        return not evaluate(body, bits)
    if tag == "and":
        return all(evaluate(p, bits) for p in body)
    return any(evaluate(p, bits) for p in body)


# ---------------------------------------------------------------------------
@dataclass
class GroundOp:
    op: Any                     # the ground operation term
    operator: Operator
    pre: int                    # facts that must hold
    neg: int                    # facts that must not hold
    nogoods: tuple[int, ...]    # fact sets that must not all hold
    other: tuple[Any, ...]      # general ground formulas that must hold
    delete: int
    add: int
    cost: float
    delete_facts: list[Any] = field(default_factory=list)
    add_facts: list[Any] = field(default_factory=list)
    _text: str | None = None

    def text(self) -> str:
        if self._text is None:
            self._text = writeq(self.op)
        return self._text

    def applicable(self, bits: int) -> bool:
        if bits & self.pre != self.pre or bits & self.neg:
            return False
        for ng in self.nogoods:
            if bits & ng == ng:
                return False
        for f in self.other:
            if not evaluate(f, bits):
                return False
        return True


class GroundTask:
    """The ground operations of a problem and its compact states."""

    def __init__(self, facts: list[Any], ops: list[GroundOp], init: int, hidden: int,
                 pool: list[Any], interchangeable: dict[tuple[str, int], tuple[int, ...]]) -> None:
        self.facts = facts
        self.index = {f: i for i, f in enumerate(facts)}
        self.ops = ops
        self.init = init
        self.hidden = hidden              # the '$new' facts: not part of a State
        self.pool = pool
        self.deferred = 0                 # facts of constants left to the state (kb.planning.task_cache.specialize)
        self._trigger: list[list[int]] = [[] for _ in facts]
        self._always: list[int] = []
        share = [0] * len(facts)
        pres = [ones(op.pre) for op in ops]
        for ids in pres:
            for i in ids:
                share[i] += 1
        for k, ids in enumerate(pres):
            if ids:
                self._trigger[min(ids, key=share.__getitem__)].append(k)
            else:
                self._always.append(k)
        self._triggers = 0                # the facts some operation is filed under
        for i, ks in enumerate(self._trigger):
            if ks:
                self._triggers |= 1 << i
        # the same, as plain tuples the successor loop reads without attribute
        # look-ups: (k, pre, neg, the op when it has more to check, kept facts, add)
        def row(k: int) -> tuple:
            op = ops[k]
            return (k, op.pre, op.neg, op if op.nogoods or op.other else None, ~op.delete, op.add)
        self._rows = [tuple(row(k) for k in ks) for ks in self._trigger]
        self._always_rows = tuple(row(k) for k in self._always)
        self._signatures(interchangeable)

    # -- states ---------------------------------------------------------------
    def bits(self, state: State | Iterable[Any]) -> int:
        """The compact form of a state (its facts must all be reachable ones)."""
        facts = state.facts if isinstance(state, State) else list(state)
        out = 0
        index = self.index
        for f in facts:
            i = index.get(f)
            if i is None:
                raise GroundingError(f"{writeq(f)} is not reachable from the problem's initial state")
            out |= 1 << i
        n = next_fresh(facts)
        nxt = index.get(Struct(NEW, (Atom(f"{FRESH_PREFIX}{n}"),)))
        if nxt is not None:
            out |= 1 << nxt
        return out

    def state(self, bits: int) -> State:
        facts = self.facts
        return State(frozenset(facts[i] for i in ones(bits & ~self.hidden)))

    def fact_bit(self, fact: Any) -> int:
        i = self.index.get(fact)
        return 0 if i is None else 1 << i

    # -- successors -------------------------------------------------------------
    def applicable(self, bits: int) -> list[int]:
        """Indices of the operations applicable in the state."""
        return [k for k, _ in self.successors(bits)]

    def successors(self, bits: int) -> list[tuple[int, int]]:
        """(operation index, the state after it) for each applicable operation."""
        out = []
        for k, pre, neg, more, keep, add in self._always_rows:
            if bits & pre == pre and not bits & neg and (more is None or more.applicable(bits)):
                out.append((k, (bits & keep) | add))
        rows = self._rows
        for i in ones(bits & self._triggers):
            for k, pre, neg, more, keep, add in rows[i]:
                if bits & pre == pre and not bits & neg and (more is None or more.applicable(bits)):
                    out.append((k, (bits & keep) | add))
        return out

    def apply(self, bits: int, k: int) -> int:
        op = self.ops[k]
        return (bits & ~op.delete) | op.add

    # -- equivalence --------------------------------------------------------------
    def _signatures(self, positions: dict[tuple[str, int], tuple[int, ...]]) -> None:
        """Per fact: the (entity, description bit) pairs it contributes (kb/state.py's
        Canonicalizer, precomputed): entities of interchangeable types are
        described by the facts that mention them, with themselves replaced."""
        abstract: dict[tuple, int] = {}
        self._mentions: list[tuple[tuple[Any, int], ...]] = []
        plain = 0
        for i, f in enumerate(self.facts):
            ps = positions.get((f.name, len(f.args))) if type(f) is Struct else None
            ents = {f.args[p] for p in ps} if ps else set()
            if not ents:
                plain |= 1 << i
                self._mentions.append(())
                continue
            out = []
            for e in ents:
                key = (f.name,) + tuple("$self" if a is e else a for a in f.args)
                b = abstract.get(key)
                if b is None:
                    b = abstract[key] = len(abstract)
                out.append((e, 1 << b))
            self._mentions.append(tuple(out))
        self._plain = plain
        # per entity: the mask of the facts that mention it, and its description
        # memoized on those facts (a state changes few of them at a time)
        masks: dict[Any, int] = {}
        for i, ms in enumerate(self._mentions):
            for e, _ in ms:
                masks[e] = masks.get(e, 0) | 1 << i
        self._entities = [(m, [(1 << i, b) for i in ones(m) for e2, b in self._mentions[i] if e2 == e], {})
                          for e, m in masks.items()]
        self._sigs: dict[int, Any] = {}
        self._vecs: dict[int, tuple[int, ...]] = {}     # state -> its entities' descriptions
        self._touch: dict[int, list[int]] = {}          # operation -> the entities it changes

    def _desc(self, j: int, bits: int) -> int:
        """Entity j's description in the state (0: the state does not mention it)."""
        mask, parts, memo = self._entities[j]
        x = bits & mask
        if not x:
            return 0
        d = memo.get(x)
        if d is None:
            d = 0
            for fb, b in parts:
                if x & fb:
                    d |= b
            memo[x] = d
        return d

    def signature(self, bits: int) -> Any:
        """(the plain facts, the sorted descriptions of the entities the state mentions)."""
        sig = self._sigs.get(bits)
        if sig is not None:
            return sig
        desc = self._desc
        vec = tuple(desc(j, bits) for j in range(len(self._entities)))
        return self._signed(bits, vec)

    def child_signature(self, parent: int, k: int, child: int) -> Any:
        """signature(child) where child = apply(parent, k): only the entities
        operation k touches are described again."""
        sig = self._sigs.get(child)
        if sig is not None:
            return sig
        vec = self._vecs.get(parent)
        if vec is None:
            return self.signature(child)
        touch = self._touch.get(k)
        if touch is None:
            op = self.ops[k]
            changed = op.delete | op.add
            touch = self._touch[k] = [j for j, (mask, _, _) in enumerate(self._entities) if mask & changed]
        if touch:
            v = list(vec)
            desc = self._desc
            for j in touch:
                v[j] = desc(j, child)
            vec = tuple(v)
        return self._signed(child, vec)

    def _signed(self, bits: int, vec: tuple) -> Any:
        self._vecs[bits] = vec
        sig = self._sigs[bits] = (bits & self._plain, tuple(sorted([d for d in vec if d])))
        return sig


_BYTE_BITS = [tuple(j for j in range(8) if b >> j & 1) for b in range(256)]


SPARSE = 10          # set bits up to which `ones` takes a bit at a time (measured: 3x faster for 1, even at 12)


def ones(x: int) -> list[int]:
    """The positions of the set bits of x, lowest first: a set bit at a time
    when there are few (an operation's conditions), else a byte at a time
    (states: a few dozen facts of a few hundred)."""
    out: list[int] = []
    if not x:
        return out
    if x.bit_count() <= SPARSE:
        while x:
            low = x & -x
            out.append(low.bit_length() - 1)
            x ^= low
        return out
    base = 0
    table = _BYTE_BITS
    for byte in x.to_bytes((x.bit_length() + 7) >> 3, "little"):
        if byte:
            for j in table[byte]:
                out.append(base + j)
        base += 8
    return out
