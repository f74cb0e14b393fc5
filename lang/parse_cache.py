"""A cache of parsed source texts, so that a warm start skips the parser.

Consulting a file parses it whole (Lark) before anything is added; the
parse depends only on the text and on the operator table and flags it
starts with, so its result -- the clauses and frames, and the operator
table and flags after the text's own op/3 and set_prolog_flag/2
directives -- is kept on disk keyed by a SHA-256 of those inputs.

  * Where: $XDG_CACHE_HOME/recall/parsed (default ~/.cache/recall/parsed);
    RECALL_CACHE_DIR names another directory; RECALL_NO_CACHE=1 turns the
    cache off.
  * Concurrent runs: an entry is written to a temporary file in the same
    directory and renamed into place (atomic), so a reader sees a whole
    entry or none.
  * Corruption: an entry carries the SHA-256 of its payload and is checked
    before it is read; a bad or stale one is never used -- the text is
    parsed again, the entry rewritten, and a note goes to stderr.
  * An entry that cannot be written (read-only disk) is simply not kept.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import sys
import tempfile
from pathlib import Path
from typing import Any

from .operators import OpTable

FORMAT = b"recall-parse-cache-1\n"


def cache_dir() -> Path | None:
    """The cache directory, or None when the cache is off."""
    if os.environ.get("RECALL_NO_CACHE", "") not in ("", "0"):
        return None
    explicit = os.environ.get("RECALL_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "recall" / "parsed"


def _key(text: str, ops: OpTable, flags: dict[str, Any]) -> str:
    h = hashlib.sha256(FORMAT)
    h.update(text.encode("utf-8", "surrogatepass"))
    h.update(repr((sorted(ops.prefix.items()), sorted(ops.infix.items()), sorted(ops.postfix.items()),
                   sorted((k, repr(v)) for k, v in flags.items()))).encode())
    return h.hexdigest()


def cached_read(read: Any, text: str, source: str, ops: OpTable, flags: dict[str, Any], on_clause: Any) -> list:
    """`read(text, source, ops, flags, on_clause=...)` through the cache: on a
    hit the items are loaded and `ops` and `flags` are updated as the parse
    would have updated them."""
    where = cache_dir()
    if where is None:
        return read(text, source, ops, flags, on_clause=on_clause)
    key = _key(text, ops, flags)
    path = where / f"{key}.bin"
    try:
        blob = path.read_bytes()
    except OSError:
        blob = None
    if blob is not None:
        entry = _decode(blob)
        if entry is not None:
            items, prefix, infix, postfix, new_flags = entry
            ops.prefix, ops.infix, ops.postfix = prefix, infix, postfix
            flags.clear()
            flags.update(new_flags)
            return items
        print(f"recall: the parse cache entry for {source} ({path}) is corrupt or stale; parsing again",
              file=sys.stderr)
    items = read(text, source, ops, flags, on_clause=on_clause)
    _store(where, path, (items, ops.prefix, ops.infix, ops.postfix, dict(flags)))
    return items


def _decode(blob: bytes) -> Any:
    payload = _checked(blob, FORMAT)
    if payload is None:
        return None
    try:
        entry = pickle.loads(payload)
    except Exception:
        return None
    if not (type(entry) is tuple and len(entry) == 5 and type(entry[0]) is list):
        return None
    return entry


def _checked(blob: bytes, fmt: bytes) -> bytes | None:
    """The payload of a cache file (format line, SHA-256 of the payload,
    payload) if it is whole, else None."""
    head = len(fmt)
    if not blob.startswith(fmt) or len(blob) < head + 32:
        return None
    digest, payload = blob[head:head + 32], blob[head + 32:]
    return payload if hashlib.sha256(payload).digest() == digest else None


def _write(path: Path, fmt: bytes, payload: bytes) -> None:
    """Write a cache file atomically (a temporary file renamed into place);
    an unwritable cache is not an error."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=".bin")
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(fmt + hashlib.sha256(payload).digest() + payload)
            os.replace(tmp, path)
        except BaseException:
            try:
                os.unlink(tmp)
            except OSError:
                pass
            raise
    except OSError:
        return


def _store(where: Path, path: Path, entry: Any) -> None:
    try:
        payload = pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return
    _write(path, FORMAT, payload)


# ---------------------------------------------------------------------------
# Compiled clause code. Generated clause functions of one shape share their
# source (constants are passed in the namespace), so one compilation serves
# them all; the code objects are also kept on disk next to the parses.

_CODES: dict[str, Any] = {}
_DISK: dict[str, Any] | None = None
_NEW: dict[str, Any] = {}
CODE_FORMAT = b"recall-code-cache-1\n"


def compile_source(source: str, filename: str) -> Any:
    """compile(source, filename, "exec"), memoized by the source text."""
    code = _CODES.get(source)
    if code is None:
        disk = _disk_codes()
        code = disk.get(source)
        if code is None:
            code = compile(source, filename, "exec")
            _NEW[source] = code
        _CODES[source] = code
    return code


def _codes_path() -> Path | None:
    where = cache_dir()
    if where is None:
        return None
    import sys as _sys
    return where / f"codes-{_sys.implementation.cache_tag}.bin"


def _disk_codes() -> dict[str, Any]:
    global _DISK
    if _DISK is None:
        _DISK = {}
        path = _codes_path()
        if path is not None:
            try:
                blob = path.read_bytes()
            except OSError:
                blob = None
            if blob is not None:
                entry = _decode_codes(blob)
                if entry is None:
                    print(f"recall: the code cache {path} is corrupt or stale; compiling again", file=sys.stderr)
                else:
                    _DISK = entry
    return _DISK


def _decode_codes(blob: bytes) -> dict[str, Any] | None:
    import marshal
    payload = _checked(blob, CODE_FORMAT)
    if payload is None:
        return None
    try:
        entry = marshal.loads(payload)
    except Exception:
        return None
    return entry if type(entry) is dict else None


def save_codes() -> None:
    """Write the code objects compiled in this process to the cache (atomic rename)."""
    import marshal
    global _DISK
    path = _codes_path()
    if path is None or not _NEW:
        return
    merged = dict(_disk_codes())
    merged.update(_NEW)
    _DISK = merged
    try:
        payload = marshal.dumps(merged)
    except ValueError:
        return
    _NEW.clear()
    _write(path, CODE_FORMAT, payload)
