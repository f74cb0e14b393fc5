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
    engine = load_kb_engine(list(files), shipped=shipped_kb, inference_limit=inference_limit,
                            prepare=install if shipped_kb else None)
    if shipped_kb:
        add_diagnosis_model(engine)
    return engine


def add_diagnosis_model(engine: Engine) -> None:
    """The shipped diagnosis model's facts and node frames, read as data
    (kb.load.load_data_file: nothing of it runs), so that the top level and
    `recall query` show them as the README says: `listing(diagnosis_rule)`,
    `show_frame(dnode_0)`. A kb file of the user's that defines them itself
    keeps its own."""
    from recall.kb.load import KB_DIR, MODEL_FACTS, MODEL_FRAME_SLOTS, load_data_file
    from recall.lang.frames import frame_store
    path = KB_DIR / "diagnosis_model.kb"
    if not path.exists() or any(key in engine.preds for key in MODEL_FACTS) \
            or "dnode_0" in frame_store(engine).frames:
        return
    load_data_file(engine, str(path), MODEL_FACTS, "diagnosis model file", frame_slots=MODEL_FRAME_SLOTS)
