"""Keeping a cache directory within its budget.

Entries are keyed by the content they came from, so every edit of a kb
file, every new version of recall and every generated fact file leaves
another one behind, and nothing reads the old ones again. A process that
writes into a directory trims it first, once: when its regular files
hold more than the budget, the least recently written go until a
quarter of the budget is free. What is removed is rebuilt when needed.
The budget is RECALL_CACHE_MAX_MB megabytes per directory (default
1024; 0 turns trimming off).

Never removed: the key file, and a write in progress (a `.tmp-` file)
unless it was left by a crash over an hour ago. Another process may be
reading an entry as it goes: its open file stays readable (POSIX), and
one that looks for it afterwards finds nothing and rebuilds it.
"""
from __future__ import annotations

import os
import sys
import time
from pathlib import Path

BUDGET_ENV = "RECALL_CACHE_MAX_MB"
DEFAULT_MB = 1024
STALE_PART_SECONDS = 3600
_trimmed: set[str] = set()           # the directories this process has trimmed
_noted: set[str] = set()


def budget() -> int:
    """The budget in bytes (0: no trimming); a bad RECALL_CACHE_MAX_MB is the default, with a note."""
    text = os.environ.get(BUDGET_ENV, "").strip()
    if not text:
        return DEFAULT_MB << 20
    try:
        mb = int(text)
        if mb < 0:
            raise ValueError
    except ValueError:
        if text not in _noted:
            _noted.add(text)
            print(f"recall: {BUDGET_ENV}={text!r} is not a number of megabytes (0 or more); "
                  f"using {DEFAULT_MB}", file=sys.stderr)
        return DEFAULT_MB << 20
    return mb << 20


def trim_once(where: Path, keep: Path, key_name: str) -> list[str]:
    """trim() the first time this process writes into `where`."""
    if str(where) in _trimmed:
        return []
    _trimmed.add(str(where))
    return trim(where, keep, key_name, budget())


def trim(where: Path, keep: Path, key_name: str, limit: int) -> list[str]:
    """Remove the oldest entries of `where` (never `keep` or the key) while
    its entries hold more than `limit` bytes, down to 3/4 of it; also
    write-in-progress files left over an hour ago. The names removed."""
    if limit <= 0:
        return []
    now = time.time()
    entries: list[tuple[float, int, str]] = []
    removed: list[str] = []
    try:
        scan = list(os.scandir(where))
    except OSError:
        return []
    for e in scan:
        try:
            if not e.is_file(follow_symlinks=False) or e.name == key_name or e.name == keep.name:
                continue
            st = e.stat(follow_symlinks=False)
        except OSError:
            continue
        if e.name.startswith("."):
            if e.name.startswith(".tmp-") and now - st.st_mtime > STALE_PART_SECONDS and _unlink(e.path):
                removed.append(e.name)
            continue
        entries.append((st.st_mtime, st.st_size, e.name))
    total = sum(size for _, size, _ in entries)
    if total <= limit:
        return removed
    entries.sort()
    target = limit - limit // 4
    for _, size, name in entries:
        if total <= target:
            break
        if _unlink(os.path.join(where, name)):
            removed.append(name)
        total -= size
    return removed


def _unlink(path: str) -> bool:
    try:
        os.unlink(path)
        return True
    except OSError:              # gone already (another process trimmed it), or not ours to remove
        return False
