"""Output files checked before a run, so that a picture, a plot or a model
that cannot be written is a usage error at once, not a failure after
minutes of simulation or training."""
from __future__ import annotations

import os
from pathlib import Path

from recall.lang import RecallError


class OutputPathError(RecallError):
    """An output path that cannot be written."""


def writable(path: str | Path, what: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """The path, once it is known to be writable with one of `suffixes`."""
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise OutputPathError(f"{what} {path}: expected a {' or '.join(suffixes)} file")
    parent = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputPathError(f"{what} {path}: is a directory")
    if not parent.is_dir():
        raise OutputPathError(f"{what} {path}: no such directory {parent}")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise OutputPathError(f"{what} {path}: permission denied")
    # The permission bits do not tell everything (a read-only mount, /proc,
    # root): open the file as the run will, and leave no trace of the check.
    existed = p.exists()
    try:
        with open(p, "ab"):
            pass
    except OSError as e:
        raise OutputPathError(f"{what} {path}: cannot be written: {e.strerror or e}") from None
    if not existed:
        p.unlink(missing_ok=True)
    return p
