"""A cache of parsed source texts, so that a warm start skips the parser.

Consulting a file parses it whole (Lark) before anything is added; the
parse depends only on the text and on the operator table and flags it
starts with, so its result -- the clauses and frames, and the operator
table and flags after the text's own op/3 and set_prolog_flag/2
directives -- is kept on disk keyed by a digest (BLAKE2b, lang.digest)
of those inputs.

  * Where: $XDG_CACHE_HOME/recall/parsed (default ~/.cache/recall/parsed);
    RECALL_CACHE_DIR names another directory; RECALL_NO_CACHE=1 turns the
    cache off.
  * Versions: the key also covers the modules whose classes an entry holds
    (reader.py, record.py, terms.py), so another version of them
    reads and writes other entries.
  * Concurrent runs: an entry is written to a temporary file in the same
    directory and renamed into place (atomic), so a reader sees a whole
    entry or none.
  * Trust: the directory is checked (owned by the user, not group- or
    world-writable) and every entry carries a MAC under a per-user key,
    verified before anything is unpickled (lang/cache_dir.py); a bad,
    forged or stale entry is never used -- the text is parsed again, the
    entry rewritten, and a note goes to stderr.
  * An entry that cannot be written (read-only disk) is simply not kept.
  * A text over MAX_TEXT characters is not kept: pickling its items, and
    unpickling them, takes about as much memory again as the items
    themselves (824,000 facts, 48 MB: 0.9 GB read, 1.9 GB read from the
    cache; under the default 1.5 GiB budget of `recall run` the entry could
    not even be written, and trying doubled the time), for a quarter of the
    time saved (bench/consult.py).
"""
from __future__ import annotations

import functools
import pickle
import sys
from pathlib import Path
from typing import Any

from . import cache_dir as cache_dir_module
from .cache_dir import load_marshal, load_pickle
from .digest import content_hash
from .memory import gc_paused
from .operators import STANDARD, OpTable
from .reader import FactRun, fact_run, read_items

FORMAT = b"recall-parse-cache-2\n"     # -2: MAC-authenticated (lang.cache_dir)
MAX_TEXT = 16_000_000


def cache_dir() -> Path | None:
    """The checked cache directory, or None when the cache is off or unfit (lang.cache_dir)."""
    return cache_dir_module.cache_dir()


@functools.lru_cache(maxsize=1)
def _classes_digest() -> bytes:
    """A digest of the modules whose classes an entry pickles: two versions
    of recall that share a cache directory keep their entries apart instead
    of overwriting each other's with one the other cannot read."""
    h = content_hash(FORMAT)
    for name in ("reader.py", "record.py", "terms.py"):
        h.update(Path(__file__).with_name(name).read_bytes())
    return h.digest()


def _key(text: str, ops: OpTable, flags: dict[str, Any]) -> str:
    h = content_hash(_classes_digest())
    h.update(text.encode("utf-8", "surrogatepass"))
    h.update(repr((sorted(ops.prefix.items()), sorted(ops.infix.items()), sorted(ops.postfix.items()),
                   sorted((k, repr(v)) for k, v in flags.items()))).encode())
    return h.hexdigest()


def cached_read(read: Any, text: str, source: str, ops: OpTable, flags: dict[str, Any], on_clause: Any,
                consulting: bool = True) -> list:
    """`read(text, source, ops, flags, on_clause=...)` through the cache: on a
    hit the items are loaded and `ops` and `flags` are updated as the parse
    would have updated them. `consulting`: the text's clauses are loaded
    next (their code is kept with the text), and a hit may hold FactRuns
    where read_items gives their clauses one by one."""
    where = cache_dir() if len(text) <= MAX_TEXT else None
    if where is None:
        if consulting:
            _current.clear()             # no key: nothing compiled next is kept with this text
        return read(text, source, ops, flags, on_clause=on_clause)
    key = _key(text, ops, flags)
    if consulting:
        _current[:] = [key]              # the code compiled next is this text's
    path = where / f"{key}.bin"
    with gc_paused():
        there, entry = load_pickle(path, FORMAT)
    if there:
        if type(entry) is tuple and len(entry) == 5 and type(entry[0]) is list:
            items, prefix, infix, postfix, new_flags = entry
            ops.prefix, ops.infix, ops.postfix = prefix, infix, postfix
            flags.clear()
            flags.update(new_flags)
            return items if consulting else _expanded(items)
        print(f"recall: the parse cache entry for {source} ({path}) is corrupt or stale; parsing again",
              file=sys.stderr)
    items = read(text, source, ops, flags, on_clause=on_clause)
    _store(where, path, (_runs(items), ops.prefix, ops.infix, ops.postfix, dict(flags)))
    return items


def read_cached(text: str, source: str, ops: OpTable | None = None, flags: dict[str, Any] | None = None) -> list:
    """read_items(text, source, ops, flags) through the cache, for a reader
    that does not consult (reader.read_term's `read`)."""
    return cached_read(read_items, text, source, (ops or STANDARD).copy(), dict(flags or {}), None,
                       consulting=False)


MIN_RUN = 8        # ground facts of one predicate in a row, kept as one FactRun


def _runs(items: list) -> list:
    """`items` with each run of MIN_RUN or more ground facts of one predicate
    (read by the fast path) as one FactRun: a tenth less to unpickle, and
    the consult adds the run without looking at its clauses one by one."""
    out: list = []
    i, n = 0, len(items)
    while i < n:
        key, j = fact_run(items, i)
        if key is not None and j - i >= MIN_RUN:
            out.append(FactRun(key[0], key[1], [c.term for c in items[i:j]], [c.line for c in items[i:j]]))
        else:
            out.extend(items[i:j])
        i = j
    return out


def _expanded(items: list) -> list:
    """The items as read_items gives them: each FactRun as its clauses."""
    if not any(type(item) is FactRun for item in items):
        return items
    out: list = []
    for item in items:
        if type(item) is FactRun:
            out.extend(item.clauses())
        else:
            out.append(item)
    return out


def read_entry(path: Path, fmt: bytes) -> bytes | None:
    """The authenticated payload of a cache file written by write_entry, or None."""
    return cache_dir_module.read_entry(path, fmt)[1]


def write_entry(path: Path, fmt: bytes, payload: bytes) -> None:
    """Write a cache file (format line, MAC, payload) atomically."""
    cache_dir_module.write_entry(path, fmt, payload)


_write = write_entry


def _store(where: Path, path: Path, entry: Any) -> None:
    try:
        with gc_paused():
            payload = pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return
    _write(path, FORMAT, payload)


# ---------------------------------------------------------------------------
# Compiled clause code. Generated clause functions of one shape share their
# source (constants are passed in the namespace), so one compilation serves
# them all; the code objects are also kept on disk, one file per consulted
# text (keyed as its parse), so a run reads the code of the texts it loads
# and no more. A code object is looked up by its source text, so whichever
# file it was kept in, it is the right one.

_CODES: dict[str, Any] = {}
_TEXT_CODES: dict[str, dict[str, Any]] = {}     # text key -> the codes kept for it
_NEW: dict[str, dict[str, Any]] = {}            # text key -> codes compiled in this process
_current: list[str] = []                        # the key of the text being consulted
CODE_FORMAT = b"recall-code-cache-3\n"
_OTHER = "other"                                # code compiled outside a consult
_SAVE_AT_EXIT: list[bool] = []                  # save_codes registered with atexit


def _text_key() -> str:
    return _current[-1] if _current else _OTHER


def current_text_key() -> str:
    """The key of the text being consulted (the code compiled for it is kept with it)."""
    return _text_key()


def consult_key() -> str | None:
    """The parse key of the text cached_read(consulting=True) read last, or
    None when it was not kept (the cache off, or the text too big)."""
    return _current[-1] if _current else None


def compile_source(source: str, filename: str, key: str | None = None) -> Any:
    """compile(source, filename, "exec"), memoized by the source text; `key`
    names the text the code is kept with (default: the one being consulted).
    Code compiled after the consult (a clause generated on its first call)
    is written out when the process ends."""
    code = _CODES.get(source)
    if code is None:
        if key is None:
            key = _text_key()
        code = _disk_codes(key).get(source)
        if code is None:
            code = compile(source, filename, "exec")
            _NEW.setdefault(key, {})[source] = code
            if not _SAVE_AT_EXIT:
                import atexit
                atexit.register(save_codes)
                _SAVE_AT_EXIT.append(True)
        _CODES[source] = code
    return code


def _codes_path(key: str) -> Path | None:
    where = cache_dir()
    if where is None:
        return None
    return where / f"codes-{sys.implementation.cache_tag}-{key}.bin"


def _disk_codes(key: str) -> dict[str, Any]:
    hit = _TEXT_CODES.get(key)
    if hit is None:
        hit = _TEXT_CODES[key] = {}
        path = _codes_path(key)
        if path is not None:
            there, entry = load_marshal(path, CODE_FORMAT)
            if there:
                if type(entry) is dict:
                    hit = _TEXT_CODES[key] = entry
                else:
                    print(f"recall: the code cache {path} is corrupt or stale; compiling again", file=sys.stderr)
    return hit


def save_codes() -> None:
    """Write the code objects compiled in this process to the cache (atomic
    rename); what is compiled after it, outside a consult, is kept apart."""
    import marshal
    _current.clear()
    for key in list(_NEW):
        new = _NEW.pop(key)
        path = _codes_path(key)
        if path is None or not new:
            continue
        merged = dict(_disk_codes(key))
        merged.update(new)
        _TEXT_CODES[key] = merged
        try:
            payload = marshal.dumps(merged)
        except ValueError:
            continue
        _write(path, CODE_FORMAT, payload)
