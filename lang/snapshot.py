"""A snapshot of a consulted engine: its clause database, indexes, frames,
operators and flags, kept in the cache and restored instead of consulting.

Consulting the shipped kb from the parse and clause caches still costs a
start-up tens of milliseconds (sixteen texts unpickled, every clause added
and indexed, the directives run, the product check's digest of every file);
restoring one pickle of the finished state costs a few.

  * Keyed by the caller's key (kb.load: the content hash of every file the
    engine came from, and of recall's code) -- the key is the file's name
    and is checked again inside it, so a snapshot of other files or another
    version is never taken for this one.
  * Data, never code. Only what consulting makes is kept: predicates,
    clauses, terms, frames, operator and flag tables, counters. A builtin, a
    stream, a tabled predicate or anything else found in the engine makes
    it refuse to snapshot (the engine is consulted every time, as before).
    The writer refuses any object of a type not in ALLOWED; the reader is
    lang.cache_dir's: the MAC under the user's key is checked before a
    byte is unpickled, and the unpickler resolves only the classes and
    constructors in ALLOWED -- no other callable can be named.
  * Generated clause code is not kept (it is code): a restored clause is
    generated again on its first call, as a consulted one is (lang.codegen),
    from the code cache.
  * A snapshot that is there but corrupt, foreign or a symlink is not used:
    one note on stderr, the engine consulted as before and the snapshot
    written again (temporary file renamed into place). One that cannot be
    written: one note, and the next run consults again.
"""
from __future__ import annotations

import io
import os
import pickle
import sys
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from . import cache_dir as cache
from . import codegen
from .compile import Clause, CStruct, Local, local_slot
from .database import Pred
from .digest import content_hash
from .dispatch import K_FLUENT, K_USER
from .frames import Frame, FrameStore, Relation, Value
from .memory import gc_paused
from .operators import OpTable
from .terms import NIL, Atom, PString, Struct, Var, _nil, variables_of

FORMAT = b"recall-engine-snapshot-1\n"
BUILTIN, USER, FLUENT = 0, 1, 2      # what a table entry was, in the table's order
_DEFER = "$defer"                    # a clause's fn while restoring: generate on first call
# The attributes a consulted engine has; any other (a tabling store, an input
# stream) means the engine holds what a snapshot cannot keep.
_ATTRIBUTES = frozenset({"table", "preds", "trail", "ops", "flags", "globals", "out", "inference_limit",
                         "inferences", "redos", "redo_mark", "deterministic", "state", "frames", "loaded_files",
                         "initialization_goals", "library_keys", "warnings", "warn", "streams"})


def _clause(head: Any, body: tuple, nvars: int, source: str | None, line: int | None, fn_key: Any) -> Clause:
    c = Clause(head, body, nvars, source, line)
    if fn_key is not False:
        c.fn = (_DEFER, fn_key)
    return c


def _pred(name: str, arity: int, clauses: list, index: dict, var_clauses: list, flags: tuple,
          source: str | None, arg_indexes: dict) -> Pred:
    p = Pred(name, arity)
    p.clauses, p.index, p.var_clauses, p.arg_indexes = clauses, index, var_clauses, arg_indexes
    p.dynamic, p.defined, p.discontiguous, p.multifile = flags
    p.source = source
    return p


def _value(term: Any, names: list[tuple[Var, str]]) -> Value:
    return Value(term, {id(v): n for v, n in names})


# What a snapshot may hold, and all the unpickler may resolve.
ALLOWED: dict[tuple[str, str], Any] = {(f.__module__, f.__qualname__): f for f in (
    Atom, _nil, Var, Struct, CStruct, local_slot, PString, _clause, _pred, _value, Frame, Relation)}
_NAMED = tuple(ALLOWED.values())


def _fn_key(c: Clause) -> Any:
    """False: the clause runs on the generic path; else the text key its
    generated code is kept under (None: the default)."""
    if c.fn is None:
        return False
    return getattr(c.fn, "text_key", None)


class _Writer(pickle.Pickler):
    """Pickles the engine's data through the constructors in ALLOWED; any
    other type (a function, a stream, a Goal holding a table cell) is refused."""

    def reducer_override(self, obj: Any) -> Any:
        t = type(obj)
        if t is Atom:
            return (_nil, ()) if obj is NIL else (Atom, (obj.name,))
        if t is Struct:
            return (Struct, (obj.name, obj.args))
        if t is CStruct:
            return (CStruct, (obj.name, obj.args, obj.depth))
        if t is Local:
            return (local_slot, (obj.i,))
        if t is PString:
            return (PString, (obj.value,))
        if t is Clause:
            if obj.erased:
                raise pickle.PicklingError("an erased clause")
            return (_clause, (obj.head, obj.body, obj.nvars, obj.source, obj.line, _fn_key(obj)))
        if t is Pred:
            return (_pred, (obj.name, obj.arity, obj.clauses, obj.index, obj.var_clauses,
                            (obj.dynamic, obj.defined, obj.discontiguous, obj.multifile), obj.source,
                            obj.arg_indexes))
        if t is Value:
            ids = set(obj.names)
            return (_value, (obj.term, [(v, obj.names[id(v)]) for v in variables_of(obj.term) if id(v) in ids]))
        if t in (Var, Frame, Relation) or any(obj is f for f in _NAMED):
            return NotImplemented           # by default; a class or constructor by its name (ALLOWED)
        raise pickle.PicklingError(f"a {t.__module__}.{t.__qualname__} cannot be kept in a snapshot")


def _order(engine: Any, fresh: Any) -> list[tuple[str, int, int]] | None:
    """The table's keys in order with what each is, or None when an entry is
    neither a user predicate, a fluent nor the builtin `fresh` has there."""
    out = []
    for key, (kind, obj) in engine.table.items():
        if kind == K_USER and engine.preds.get(key) is obj:
            out.append((key[0], key[1], USER))
        elif kind == K_FLUENT and obj is None:
            out.append((key[0], key[1], FLUENT))
        else:
            base = fresh.table.get(key)
            if base is None or base[0] != kind or getattr(base[1], "__code__", base[1]) \
                    is not getattr(obj, "__code__", obj):
                return None
            out.append((key[0], key[1], BUILTIN))
    return out


def state_of(engine: Any, fresh: Any, key: str) -> dict[str, Any] | None:
    """What a snapshot of `engine` keeps, or None when it holds something a
    snapshot cannot (see _ATTRIBUTES, _order). `fresh`: an engine built as
    `engine` was before anything was consulted."""
    if set(vars(engine)) - _ATTRIBUTES or engine.trail or engine.state is not None:
        return None
    streams = engine.streams
    if len(streams.by_id) != 3 or streams.current_input is not streams.user_input \
            or streams.current_output is not streams.user_output or len(streams.aliases) != 3:
        return None
    order = _order(engine, fresh)
    if order is None or {(n, a) for n, a, what in order if what == BUILTIN} != set(fresh.table):
        return None
    store = engine.frames
    if store is not None and (store._active or set(vars(store)) != {"engine", "frames", "relations", "layouts",
                                                                      "_active"}):
        return None
    return {"key": key, "order": order, "preds": engine.preds,
            "ops": (engine.ops.prefix, engine.ops.infix, engine.ops.postfix), "flags": engine.flags,
            "globals": engine.globals, "loaded_files": engine.loaded_files,
            "library_keys": sorted(engine.library_keys), "initialization_goals": engine.initialization_goals,
            "warnings": engine.warnings,
            "counters": (engine.inference_limit, engine.inferences, engine.redos, engine.redo_mark,
                         engine.deterministic),
            "frames": None if store is None else (store.frames, store.relations, store.layouts)}


def path_for(name: str, key: str) -> Path | None:
    where = cache.cache_dir()
    return None if where is None else where / f"snapshot-{name}-{key[:32]}.bin"


def save(engine: Any, fresh: Any, name: str, key: str) -> bool:
    """Keep a snapshot of `engine` as `name` (an engine that holds what a
    snapshot cannot is not kept); True when it was written."""
    path = path_for(name, key)
    if path is None:
        return False
    state = state_of(engine, fresh, key)
    if state is None:
        return False
    buf = io.BytesIO()
    try:
        with gc_paused():
            _Writer(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(state)
    except Exception:                  # a type it refuses, a term too deep: not kept
        return False
    why = cache.write_entry(path, FORMAT, buf.getvalue())
    if why is not None:
        _note(path, f"cannot be written ({why}); the kb is consulted on each run")
        return False
    _prune(path)
    return True


def _prune(kept: Path) -> None:
    """Remove the snapshots of the same configuration under other keys
    (another version of the files or of recall)."""
    head = kept.name.rsplit("-", 1)[0] + "-"
    try:
        for entry in os.scandir(kept.parent):
            if entry.name.startswith(head) and entry.name.endswith(".bin") and entry.name != kept.name:
                os.unlink(entry.path)
    except OSError:
        pass


def restore(fresh: Any, name: str, key: str) -> bool:
    """Give `fresh` (an engine built as the snapshot's was, nothing
    consulted, no library) the state kept as `name`, if it is there, whole,
    authentic and of `key`; False (and `fresh` untouched) otherwise."""
    path = path_for(name, key)
    if path is None:
        return False
    with gc_paused():
        there, state = cache.load_pickle(path, FORMAT, allowed=ALLOWED)
        if not there:
            return False
        if not _fits(state, key, fresh):
            _note(path, "is corrupt, foreign or stale; consulting the kb and writing it again")
            return False
        _apply(fresh, state)
    return True


def _fits(state: Any, key: str, fresh: Any) -> bool:
    if type(state) is not dict or state.get("key") != key or type(state.get("preds")) is not dict:
        return False
    try:
        builtins = {(n, a) for n, a, what in state["order"] if what == BUILTIN}
        return builtins == set(fresh.table) and all(type(p) is Pred for p in state["preds"].values())
    except (KeyError, TypeError, ValueError):
        return False


def _apply(engine: Any, state: dict[str, Any]) -> None:
    preds = state["preds"]
    cells = engine.table
    table: dict[tuple[str, int], Any] = {}
    for name, arity, what in state["order"]:
        key = (name, arity)
        table[key] = cells[key] if what == BUILTIN else [K_USER, preds[key]] if what == USER else [K_FLUENT, None]
    for p in preds.values():
        for c in p.clauses:
            if type(c.fn) is tuple:
                c.fn = codegen.on_first_call(c, engine, c.fn[1])
    engine.table, engine.preds = table, preds
    engine.ops = OpTable(*state["ops"])
    engine.flags, engine.globals = state["flags"], state["globals"]
    engine.loaded_files, engine.library_keys = state["loaded_files"], set(state["library_keys"])
    engine.initialization_goals, engine.warnings = state["initialization_goals"], state["warnings"]
    (engine.inference_limit, engine.inferences, engine.redos, engine.redo_mark,
     engine.deterministic) = state["counters"]
    if state["frames"] is not None:
        store = engine.frames = FrameStore(engine)
        store.frames, store.relations, store.layouts = state["frames"]


_noted: set[str] = set()


def _note(path: Path, why: str) -> None:
    if str(path) not in _noted:
        _noted.add(str(path))
        print(f"recall: the engine snapshot {path} {why}", file=sys.stderr)


def file_digest(paths: list[str], *parts: bytes, code: Iterable[str] = ()) -> str:
    """A digest of the files at `paths` (name and content, in order), of
    `parts`, and of the `code` files by name, size and modification time --
    as the interpreter checks a module's source against its bytecode: reading
    recall's 50 modules would be 1.3 ms of every start. A snapshot's key."""
    h = content_hash(FORMAT)
    for part in parts:
        h.update(content_hash(part).digest())
    for p in paths:
        with open(p, "rb") as f:
            h.update(p.encode("utf-8", "surrogatepass") + b"\0" + content_hash(f.read()).digest())
    for p in code:
        st = os.stat(p)
        h.update(f"{p}\0{st.st_size}\0{st.st_mtime_ns}\0".encode("utf-8", "surrogatepass"))
    return h.hexdigest()


def code_files(*folders: Path) -> list[str]:
    """The source files of recall in `folders` (.py, .pl, .lark, recursively), sorted: what a
    snapshot's key covers as "recall's version"."""
    out: list[str] = []
    stack = [str(f) for f in folders]
    while stack:
        top = stack.pop()
        try:
            entries = list(os.scandir(top))
        except OSError:
            continue
        for e in entries:
            if e.is_dir(follow_symlinks=False):
                if e.name != "__pycache__":
                    stack.append(e.path)
            elif e.name.endswith((".py", ".pl", ".lark")):
                out.append(e.path)
    return sorted(out)


LANG_DIR = Path(__file__).resolve().parent
