"""The compiled clauses of a consulted text, kept beside its parse.

Compiling the kb's rules (variables to slots, lang.compile) was half of a
warm start once the parse came from the cache. It depends only on the
parsed terms, so the compiled heads and bodies of a text are kept in the
cache directory under the text's parse key, and a consult of the same text
takes them instead of compiling again.

  * Keyed by the text's parse key (its text, operator table and flags) and
    a digest of the modules whose classes the entry holds (compile.py,
    terms.py): an entry from another version of them is another file.
  * Trusted as the parse cache is (lang.cache_dir): the MAC is verified
    before anything is unpickled; then the entry's shape is checked against
    the items it belongs to, and an entry that does not fit is not used --
    the clauses are compiled again, the entry rewritten, one note on stderr.
  * Ground facts are not kept: compiling one is a check that it is ground
    (the term is its own compiled head), cheaper than reading it back.
"""
from __future__ import annotations

import functools
import pickle
import sys
from pathlib import Path
from typing import Any

from . import cache_dir as cache
from .compile import Clause, CStruct
from .digest import content_hash
from .memory import gc_paused
from .terms import Atom, Struct

FORMAT = b"recall-compiled-clauses-1\n"
GROUND = 0          # in an entry: a ground fact, compiled from its term


@functools.lru_cache(maxsize=1)
def _classes_digest() -> str:
    h = content_hash(FORMAT)
    for name in ("compile.py", "terms.py"):
        h.update(Path(__file__).with_name(name).read_bytes())
    return h.hexdigest()[:16]


def _path(text_key: str) -> Path | None:
    where = cache.cache_dir()
    if where is None:
        return None
    return where / f"compiled-{_classes_digest()}-{text_key}.bin"


def load(text_key: str | None, n_items: int, source: str) -> list[Any] | None:
    """The kept compiled clauses of the text with parse key `text_key` (one
    entry per item: None, GROUND or (key, head, body, nvars)), or None."""
    path = _path(text_key) if text_key is not None else None
    if path is None:
        return None
    with gc_paused():
        there, entry = cache.load_pickle(path, FORMAT)
    if not there:
        return None
    if _fits(entry, n_items):
        return entry
    print(f"recall: the compiled clause cache for {source} ({path}) is corrupt or stale; compiling again",
          file=sys.stderr)
    return None


def _fits(entry: Any, n_items: int) -> bool:
    if type(entry) is not list or len(entry) != n_items:
        return False
    for e in entry:
        if e is None or e is GROUND:
            continue
        if type(e) is not tuple or len(e) != 4:
            return False
        key, head, body, nvars = e
        if not (type(key) is tuple and len(key) == 2 and type(key[0]) is str and type(key[1]) is int
                and type(body) is tuple and type(nvars) is int and nvars >= 0):
            return False
        if type(head) not in (Atom, Struct, CStruct):
            return False
    return True


def entry_of(term: Any, key: tuple[str, int] | None, clause: Clause | None) -> Any:
    """What is kept for one item: None (not a clause, or one that failed to
    compile), GROUND, or the compiled clause as plain data."""
    if clause is None or key is None:
        return None
    if clause.head is term and not clause.body:
        return GROUND
    return (key, clause.head, clause.body, clause.nvars)


def keep(text_key: str | None, entries: list[Any]) -> None:
    """Write the entry of a text; one that cannot be written is not kept."""
    path = _path(text_key) if text_key is not None else None
    if path is None or all(e is None or e is GROUND for e in entries):
        return
    try:
        with gc_paused():
            payload = pickle.dumps(entries, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:
        return
    cache.write_entry(path, FORMAT, payload)
