"""recall: learning failure-recovery knowledge for a robotic assembly cell.

The distribution claims this one import name; the source folders `lang/`,
`kb/`, `sim/` and `repl/` install beneath it as `recall.lang`, `recall.kb`,
`recall.sim` and `recall.repl` (see `package-dir` in pyproject.toml).

`__version__` is looked up in the installed metadata when first asked for
(importlib.metadata costs ~20 ms, more than many commands' own imports).
"""
from __future__ import annotations


def __getattr__(name: str) -> str:
    if name != "__version__":
        raise AttributeError(f"module 'recall' has no attribute {name!r}")
    from importlib import metadata
    try:
        version = metadata.version("recall")
    except metadata.PackageNotFoundError:     # run from a source tree that was never installed
        version = "0+unknown"
    globals()["__version__"] = version
    return version
