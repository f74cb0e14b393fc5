"""Output files written whole or not at all, never through a link.

A picture or a plot is written to a temporary file in the directory of its
path, then renamed onto the path: a reader never sees half a file, a failed
write leaves what was there, and a symlink at the path is replaced, not
written through (repl/output_paths.py refuses one before the run anyway).
"""
from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any


def write_replacing(path: str | Path, write: Callable[[Path], Any]) -> Path:
    """Call `write(tmp)` on a temporary file beside `path`, with its suffix
    (a writer that picks the format by the suffix sees the right one), then
    rename it onto `path`. The file gets the mode of the file it replaces, or
    the usual mode for a new file (0666 less the umask)."""
    path = Path(path)
    parent = path.parent if str(path.parent) else Path(".")
    fd, name = tempfile.mkstemp(dir=parent, prefix=f".{path.stem}-", suffix=path.suffix)
    os.close(fd)
    tmp = Path(name)
    try:
        write(tmp)
        try:
            st = os.lstat(path)
            mode = stat.S_IMODE(st.st_mode) if stat.S_ISREG(st.st_mode) else None
        except OSError:
            mode = None
        if mode is None:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
