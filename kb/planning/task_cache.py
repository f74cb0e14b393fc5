"""Ground tasks kept on disk, so that a warm run skips the grounding.

A ground task depends only on the kb (its files), the initial state and the
size of the pool of new objects, so it is kept keyed by a digest
(lang.digest) of those (and of the code that builds it: the size and time of the modules of
recall.kb and recall.lang). Entries live beside the parse cache
(lang/cache_dir.py: $XDG_CACHE_HOME/recall/parsed/tasks, RECALL_CACHE_DIR,
RECALL_NO_CACHE=1), in a directory checked to be the user's own, written
atomically and authenticated by a MAC under the user's key before they
are unpickled: a corrupt, forged or unreadable entry is rebuilt, with a
note on stderr, never trusted.

Beside the exact task of a state, a family task is kept: grounded from the
first state with these constants, with the deferred ones (planning.kb's
grounding_deferred/1: defective/1) left to the state, it is cut down for
each other state of its family (specialize), in milliseconds: a failure
with another defect, or met at another point of the plan, is not grounded
again.

Only an engine whose every clause came from files can be keyed so (the
files are read again to hash them): a text consulted from a string, or an
engine that was changed at run time, is not cached -- the caller says so by
leaving Domain.disk_cache off, the default; the commands that load files and
plan at once turn it on.
"""
from __future__ import annotations

import pickle
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from recall.kb.planning.grounding import _fk, _text
from recall.kb.planning.task import GroundingError, GroundOp, GroundTask, _and, _not, _or, ones
from recall.kb.sources import kb_digest
from recall.lang.cache_dir import load_pickle, subdir, write_entry

FORMAT = b"recall-task-cache-2\n"          # -2: MAC-authenticated (lang.cache_dir)
FAMILY_FORMAT = b"recall-task-family-2\n"
def task_key(engine: Any, initial: Iterable[Any], pool_size: int, inert: frozenset = frozenset()) -> str | None:
    """The key of a ground task, or None when the engine's clauses do not all
    come from files. Files of `inert` facts cannot change a ground task, so
    situations share the task of their problem."""
    return _keyed(engine, FORMAT, inert, initial, f";pool={pool_size}")


def family_key(engine: Any, constants: Iterable[Any], first_new: int, pool_size: int,
               inert: frozenset = frozenset()) -> str | None:
    """The key of the family task of every initial state with these
    constant facts (those no operation changes, the deferred ones aside) and
    this pool of new objects: grounded once, it is specialized to each (see
    specialize)."""
    return _keyed(engine, FAMILY_FORMAT, inert, constants, f";first={first_new};pool={pool_size}")


def _keyed(engine: Any, salt: bytes, inert: frozenset, facts: Iterable[Any], tail: str) -> str | None:
    from recall.lang import writeq

    h = kb_digest(engine, salt, inert)
    if h is None:
        return None
    h.update(repr(sorted(writeq(f) for f in facts)).encode("utf-8", "surrogatepass"))
    h.update(tail.encode())
    return h.hexdigest()


def specialize(task: GroundTask, initial: Iterable[Any], interchangeable: dict) -> GroundTask | None:
    """The task of `initial`, made from `task`, a task of its family grounded
    with its deferred constants left to the state (task.deferred, the facts
    they may have); None when `initial` has facts the task does not know.

    The deferred facts `initial` holds are true in every state, the others
    never: an operation that needs one false, or forbids one true, is
    dropped, and the conditions are simplified as grounding would decide
    them. What is left is cut to the facts reachable from `initial` (a
    relaxed closure over the operations' whole positive preconditions): an
    operation that needs a fact outside it can never apply, and a condition
    on such a fact is decided too."""
    try:
        start = task.bits(initial)
    except GroundingError:
        return None
    true = start & task.deferred
    absent = task.deferred & ~true              # deferred facts this state does not hold: never true
    ops = []
    for op in task.ops:
        if op.pre & absent or op.neg & true or op.nogoods and any(ng & ~true == 0 for ng in op.nogoods):
            continue
        ops.append(op)
    reached = start
    pending = ops
    while True:
        waiting = []
        for op in pending:
            if reached & op.pre == op.pre:
                reached |= op.add
            else:
                waiting.append(op)
        if len(waiting) == len(pending):
            break
        pending = waiting
    never = {id(op) for op in pending}          # their preconditions are never all reached
    false = ((1 << len(task.facts)) - 1) & ~reached     # the absent deferred facts among them
    facts = sorted((task.facts[i] for i in ones(reached)), key=_text)
    where = {_fk(f): i for i, f in enumerate(facts)}
    move = {i: where[_fk(task.facts[i])] for i in ones(reached)}
    bits = _Renumbering(move, len(task.facts))

    out = []
    for op in ops:
        if id(op) in never:
            continue
        neg = op.neg & ~true & ~false
        nogoods = []
        for ng in op.nogoods:
            if ng & false:
                continue
            rest = ng & ~true
            if rest & (rest - 1):
                nogoods.append(bits(rest))
            else:
                neg |= rest
        other = []
        dead = False
        for f in op.other:
            g = _restricted(f, true, false, move)
            if g is False:
                dead = True
                break
            if g is not True:
                other.append(g)
        if dead:
            continue
        out.append(GroundOp(op.op, op.operator, bits(op.pre & ~true), bits(neg), tuple(nogoods), tuple(other),
                            bits(op.delete), bits(op.add), op.cost, op.delete_facts, op.add_facts))
    return GroundTask(facts, out, bits(start), bits(task.hidden), task.pool, interchangeable)


class _Renumbering:
    """A fact mask of the family task as a mask of the specialized one
    (`move`: old index -> new; facts not in it dropped). Called some 1,300
    times a specialization, on masks of a few facts each, two thirds of
    them met before (the operations of one task share conditions and
    effects): each mask renumbered once, a set bit at a time."""

    def __init__(self, move: dict[int, int], size: int) -> None:
        self._bit = [0] * size
        for old, new in move.items():
            self._bit[old] = 1 << new
        self._done: dict[int, int] = {0: 0}

    def __call__(self, mask: int) -> int:
        hit = self._done.get(mask)
        if hit is None:
            hit = 0
            bit = self._bit
            for i in ones(mask):
                hit |= bit[i]
            self._done[mask] = hit
        return hit


def _restricted(f: Any, true: int, false: int, move: dict[int, int]) -> Any:
    """A ground formula with the facts of `true` and `false` decided, the others renumbered."""
    if f is True or f is False:
        return f
    if type(f) is int:
        return True if true >> f & 1 else False if false >> f & 1 else move[f]
    tag, body = f
    if tag == "not":
        return _not(_restricted(body, true, false, move))
    parts = [_restricted(p, true, false, move) for p in body]
    return _and(parts) if tag == "and" else _or(parts)


def _path(key: str) -> Path | None:
    where = subdir("tasks")
    return None if where is None else where / f"{key}.bin"


def load_task(key: str, operators: dict[str, Any]) -> GroundTask | None:
    """The cached task of `key` with its operations linked to `operators` (by name), or None."""
    path = _path(key)
    if path is None:
        return None
    there, entry = load_pickle(path, FORMAT)
    if not there:
        return None
    if not (type(entry) is tuple and len(entry) == 7):
        print(f"recall: the ground task cache entry {path} is corrupt or stale; grounding again", file=sys.stderr)
        return None
    facts, ops, init, hidden, pool, interchangeable, deferred = entry
    try:
        ground = [GroundOp(op, operators[name], pre, neg, nogoods, other, delete, add, cost, dl, al)
                  for op, name, pre, neg, nogoods, other, delete, add, cost, dl, al in ops]
    except (KeyError, TypeError, ValueError):
        print(f"recall: the ground task cache entry {path} does not fit the kb; grounding again", file=sys.stderr)
        return None
    task = GroundTask(facts, ground, init, hidden, pool, interchangeable)
    task.deferred = deferred
    return task


def store_task(keys: str | Iterable[str | None], task: GroundTask, interchangeable: dict) -> None:
    """Keep the task under each of `keys` (an unwritable cache is not an error)."""
    paths = [p for p in (_path(k) for k in ([keys] if isinstance(keys, str) else keys) if k is not None)
             if p is not None]
    if not paths:
        return
    ops = [(o.op, o.operator.name, o.pre, o.neg, o.nogoods, o.other, o.delete, o.add, o.cost,
            o.delete_facts, o.add_facts) for o in task.ops]
    try:
        payload = pickle.dumps((task.facts, ops, task.init, task.hidden, task.pool, interchangeable, task.deferred),
                               protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return
    for path in paths:
        write_entry(path, FORMAT, payload)
