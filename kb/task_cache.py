"""Ground tasks kept on disk, so that a warm run skips the grounding.

A ground task depends only on the kb (its files), the initial state and the
size of the pool of new objects, so it is kept keyed by a SHA-256 of those
(and of the code that builds it: the size and time of the modules of
recall.kb and recall.lang). Entries live beside the parse cache
(lang/parse_cache.py: $XDG_CACHE_HOME/recall/parsed/tasks, RECALL_CACHE_DIR,
RECALL_NO_CACHE=1), written atomically and checked by their digest before
they are read: a corrupt or unreadable entry is rebuilt, with a note on
stderr, never trusted.

Only an engine whose every clause came from files can be keyed so (the
files are read again to hash them): a text consulted from a string, or an
engine that was changed at run time, is not cached -- the caller says so by
leaving Domain.disk_cache off, the default; the commands that load files and
plan at once turn it on.
"""
from __future__ import annotations

import copy
import hashlib
import pickle
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from recall.lang.parse_cache import cache_dir, read_entry, write_entry

from .task import GroundingError, GroundOp, GroundTask

FORMAT = b"recall-task-cache-1\n"
FAMILY_FORMAT = b"recall-task-family-1\n"
_CODE = [Path(__file__).resolve().parent, Path(__file__).resolve().parent.parent / "lang"]


def _code_digest() -> bytes:
    h = hashlib.sha256()
    for folder in _CODE:
        for p in sorted(folder.glob("*.py")):
            st = p.stat()
            h.update(f"{p.name}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.digest()


def kb_digest(engine: Any, salt: bytes, inert: frozenset = frozenset()) -> Any:
    """A SHA-256 (a hashlib object, salted) of what the engine's clauses came
    from -- the library and every consulted file -- and of the code that
    reads them, or None when a clause did not come from a file. A file of
    facts of `inert` predicates only (no rule, no directive: a situation's
    facts, say) is left out."""
    from recall.lang.library import _library_text

    h = hashlib.sha256(salt)
    h.update(_code_digest())
    for source in engine.loaded_files:
        if source == "library":
            h.update(b"library\0" + _library_text().encode("utf-8", "surrogatepass"))
            continue
        try:
            data = Path(source).read_bytes()
        except OSError:
            return None
        if inert and b":-" not in data and set(engine.loaded_files[source]) <= inert:
            continue
        h.update(source.encode("utf-8", "surrogatepass") + b"\0" + hashlib.sha256(data).digest())
    return h


def task_key(engine: Any, initial: Iterable[Any], pool_size: int, inert: frozenset = frozenset()) -> str | None:
    """The key of a ground task, or None when the engine's clauses do not all
    come from files. Files of `inert` facts cannot change a ground task, so
    situations share the task of their problem."""
    return _keyed(engine, FORMAT, inert, initial, f";pool={pool_size}")


def family_key(engine: Any, constants: Iterable[Any], first_new: int, pool_size: int,
               inert: frozenset = frozenset()) -> str | None:
    """The key of the ground tasks of every initial state with these
    constant facts (those no operation changes) and this pool of new
    objects: one of them serves another whose relaxed closure is the same
    (see rebase)."""
    return _keyed(engine, FAMILY_FORMAT, inert, constants, f";first={first_new};pool={pool_size}")


def _keyed(engine: Any, salt: bytes, inert: frozenset, facts: Iterable[Any], tail: str) -> str | None:
    from recall.lang import writeq

    h = kb_digest(engine, salt, inert)
    if h is None:
        return None
    h.update(repr(sorted(writeq(f) for f in facts)).encode("utf-8", "surrogatepass"))
    h.update(tail.encode())
    return h.hexdigest()


def rebase(task: GroundTask, initial: Iterable[Any]) -> GroundTask | None:
    """`task` with `initial` as its initial state, or None when that would not
    be the task grounding from `initial` gives.

    Grounding reaches facts by a relaxed fixpoint from the initial facts,
    and the reached facts decide the task (its operations, and how their
    negations are compiled). The facts of `task` are closed under that
    fixpoint, so starting from any initial facts among them reaches a
    subset; when the closure of `initial` over the task's own operations --
    a stricter rule, their whole positive preconditions -- is every fact of
    the task, grounding from `initial` reaches exactly those facts and gives
    the same task, up to its initial state."""
    try:
        start = task.bits(initial)
    except GroundingError:
        return None
    everything = (1 << len(task.facts)) - 1
    reached = start
    pending = task.ops
    while reached != everything:
        waiting = []
        for op in pending:
            if reached & op.pre == op.pre:
                reached |= op.add
            else:
                waiting.append(op)
        if len(waiting) == len(pending):
            return None
        pending = waiting
    out = copy.copy(task)
    out.init = start
    return out


def _path(key: str) -> Path | None:
    where = cache_dir()
    return None if where is None else where / "tasks" / f"{key}.bin"


def load_task(key: str, operators: dict[str, Any]) -> GroundTask | None:
    """The cached task of `key` with its operations linked to `operators` (by name), or None."""
    path = _path(key)
    if path is None:
        return None
    try:
        blob = path.read_bytes()
    except OSError:
        return None
    payload = read_entry(blob, FORMAT)
    entry = None
    if payload is not None:
        try:
            entry = pickle.loads(payload)
        except Exception:
            entry = None
    if not (type(entry) is tuple and len(entry) == 6):
        print(f"recall: the ground task cache entry {path} is corrupt or stale; grounding again", file=sys.stderr)
        return None
    facts, ops, init, hidden, pool, interchangeable = entry
    try:
        ground = [GroundOp(op, operators[name], pre, neg, nogoods, other, delete, add, cost, dl, al)
                  for op, name, pre, neg, nogoods, other, delete, add, cost, dl, al in ops]
    except (KeyError, TypeError, ValueError):
        print(f"recall: the ground task cache entry {path} does not fit the kb; grounding again", file=sys.stderr)
        return None
    return GroundTask(facts, ground, init, hidden, pool, interchangeable)


def store_task(keys: str | Iterable[str | None], task: GroundTask, interchangeable: dict) -> None:
    """Keep the task under each of `keys` (an unwritable cache is not an error)."""
    paths = [p for p in (_path(k) for k in ([keys] if isinstance(keys, str) else keys) if k is not None)
             if p is not None]
    if not paths:
        return
    ops = [(o.op, o.operator.name, o.pre, o.neg, o.nogoods, o.other, o.delete, o.add, o.cost,
            o.delete_facts, o.add_facts) for o in task.ops]
    try:
        payload = pickle.dumps((task.facts, ops, task.init, task.hidden, task.pool, interchangeable),
                               protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return
    for path in paths:
        write_entry(path, FORMAT, payload)
