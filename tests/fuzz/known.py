"""Failures the fuzz suite knows of in files other developers own, each with
the file to fix. The random tests set an outcome explained by one of these
aside (it is pinned, as xfail, in test_known_failures.py), so that they keep
searching for new ones."""
from __future__ import annotations

import re

from .forkrun import Outcome

# (pattern on stderr, the file or area that owns the fix)
KNOWN_STDERR: list[tuple[str, str]] = [
    (r"internal error: ValueError: Exceeds the limit \(\d+ digits\)", "lang/writer.py: big integers"),
    (r"internal error: ValueError: chr\(\) arg not in range", "lang/builtins.py: char_code/atom_codes guard"),
    (r"internal error: (ZeroDivisionError|OverflowError|ValueError: math domain error)",
     "lang/arith.py: evaluation errors"),
    (r"internal error: RecursionError", "lang/reader.py: the reader recurses in Python"),
    (r"internal error: MemoryError", "lang/engine.py: the memory budget"),
]


def known_cause(outcome: Outcome) -> str | None:
    """The owner of the fix when every problem of the outcome is a known one."""
    if outcome.timed_out:
        return None
    for pattern, owner in KNOWN_STDERR:
        if re.search(pattern, outcome.err):
            return owner
    return None
