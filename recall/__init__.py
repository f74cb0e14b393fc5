"""recall: learning failure-recovery knowledge for a robotic assembly cell.

The distribution claims this one import name; the source folders `lang/`,
`kb/`, `sim/` and `repl/` install beneath it as `recall.lang`, `recall.kb`,
`recall.sim` and `recall.repl` (see `package-dir` in pyproject.toml).
"""
from __future__ import annotations

import os
import sys


def _version() -> str:
    """The installed distribution's version, read from its METADATA file
    (importlib.metadata costs a third of a fast command's start-up)."""
    for base in sys.path:
        try:
            names = os.listdir(base or ".")
        except OSError:
            continue
        for name in names:
            if name.startswith("recall-") and name.endswith(".dist-info") and name[7:8].isdigit():
                try:
                    with open(os.path.join(base or ".", name, "METADATA"), encoding="utf-8") as f:
                        for line in f:
                            if line.startswith("Version:"):
                                return line.split(":", 1)[1].strip()
                            if not line.strip():
                                break
                except OSError:
                    continue
    from importlib import metadata
    try:
        return metadata.version("recall")
    except metadata.PackageNotFoundError:     # run from a source tree that was never installed
        return "0+unknown"


def __getattr__(name: str) -> str:
    if name == "__version__":
        value = _version()
        globals()["__version__"] = value
        return value
    raise AttributeError(f"module 'recall' has no attribute {name!r}")
