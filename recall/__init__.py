"""recall: learning failure-recovery knowledge for a robotic assembly cell.

The distribution claims this one import name; the source folders `lang/`,
`kb/`, `sim/` and `repl/` install beneath it as `recall.lang`, `recall.kb`,
`recall.sim` and `recall.repl` (see `package-dir` in pyproject.toml).
"""
from __future__ import annotations

from importlib import metadata

try:
    __version__ = metadata.version("recall")
except metadata.PackageNotFoundError:     # run from a source tree that was never installed
    __version__ = "0+unknown"
