"""Output files checked before a run, so that a picture, a plot or a model
that cannot be written is a usage error at once, not a failure after
minutes of simulation or training.

The check creates nothing at the path and follows no link: an existing
symlink (dangling or not) or anything but a regular file is refused, and
the parent directory is tried by a temporary file of its own, removed at
once. The outputs are then written to a temporary file in that directory
and renamed onto the path (recall.sim.output.write_replacing).
"""
from __future__ import annotations

import os
import stat
import tempfile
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
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputPathError(f"{what} {path}: cannot be written: {e.strerror or e}") from None
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise OutputPathError(f"{what} {path}: is a symbolic link (recall does not write through links)")
        if stat.S_ISDIR(st.st_mode):
            raise OutputPathError(f"{what} {path}: is a directory")
        if not stat.S_ISREG(st.st_mode):
            raise OutputPathError(f"{what} {path}: is not a regular file")
    if not parent.is_dir():
        raise OutputPathError(f"{what} {path}: no such directory {parent}")
    if not os.access(parent, os.W_OK) or (st is not None and not os.access(p, os.W_OK)):
        raise OutputPathError(f"{what} {path}: permission denied")
    # The permission bits do not tell everything (a read-only mount, /proc,
    # root): make a temporary file in the directory, as the write will, and
    # remove it.
    try:
        fd, name = tempfile.mkstemp(dir=parent, prefix=f".{p.stem}-", suffix=p.suffix)
    except OSError as e:
        raise OutputPathError(f"{what} {path}: cannot be written: {e.strerror or e}") from None
    os.close(fd)
    os.unlink(name)
    return p
