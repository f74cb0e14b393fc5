"""Building an engine for a command: the shipped kb (when wanted) and the
user's files, with load errors turned into one clear message."""
from __future__ import annotations

from collections.abc import Iterable

from recall.lang import Engine

DEFAULT_INFERENCE_LIMIT = 10_000_000


def shipped_kb_files() -> list[str]:
    """The Cranfield kb in load order, or nothing while kb/ does not ship one."""
    try:
        from recall.kb import default_kb_files
    except ImportError:
        return []
    return list(default_kb_files())


def _kb_builtins(engine: Engine) -> None:
    """What the shipped kb adds to the engine (fluent declarations, the episode store)."""
    try:
        from recall import kb
        from recall.kb.repl_commands import install
    except ImportError:
        return
    if hasattr(kb, "install"):
        kb.install(engine)
    install(engine)


def load_engine(files: Iterable[str], shipped_kb: bool = False,
                inference_limit: int = DEFAULT_INFERENCE_LIMIT) -> Engine:
    """Consult `files` (after the shipped kb if asked). Raises a RecallError
    (syntax error with file:line:col, missing file) on the first bad file."""
    engine = Engine()
    if shipped_kb:
        _kb_builtins(engine)
    for path in (shipped_kb_files() if shipped_kb else []) + list(files):
        engine.consult_file(path)
    engine.inference_limit = inference_limit
    return engine
