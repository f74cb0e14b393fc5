"""Building an engine for a command: kb.load's one loader, with the
predicates the top level adds (the episode store, planning and recovery)."""
from __future__ import annotations

from collections.abc import Iterable

from recall.kb import load_engine as load_kb_engine
from recall.lang import Engine
from recall.repl.kb_predicates import install

DEFAULT_INFERENCE_LIMIT = 10_000_000


def load_engine(files: Iterable[str], shipped_kb: bool = False,
                inference_limit: int = DEFAULT_INFERENCE_LIMIT) -> Engine:
    """Consult `files` (after the shipped kb, checked, if asked). Raises a
    RecallError (syntax error with file:line:col, missing file, a product
    the cell cannot make) on the first bad file."""
    files = list(files)
    # the diagnosis model is part of the snapshot when the shipped kb is alone
    engine = load_kb_engine(files, shipped=shipped_kb, inference_limit=inference_limit,
                            prepare=install if shipped_kb else None, shipped_model=shipped_kb and not files)
    if shipped_kb and files:
        add_diagnosis_model(engine)
    return engine


def add_diagnosis_model(engine: Engine) -> None:
    """The shipped diagnosis model, read as data, for the top level and
    `recall query` (kb.load.add_shipped_model); a kb file of the user's that
    defines it itself keeps its own."""
    from recall.kb import add_shipped_model
    add_shipped_model(engine)
