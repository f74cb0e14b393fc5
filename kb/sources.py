"""What the engine's clauses came from, as one digest.

The product check's marker and the ground-task cache both keep results
keyed by the kb they were computed from: the library, every consulted file
and the code that reads them. A situation file (facts about one failure,
which no operator reads) does not change what the kb is, so it is left out.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from recall.lang.digest import content_hash

KB_DIR = Path(__file__).resolve().parent

# The predicates of a situation file: facts about one failure, which no
# operator's conditions read (a file of these alone does not change what
# the kb is, so the digests below leave it out).
SITUATION_FACTS = frozenset({("failure_situation", 4), ("plan_before_failure", 3),
                             ("recovery_demonstration", 2), ("failure_observation", 3)})

# The predicates of the learned diagnosis model (kb/diagnosis_model.kb, as
# TreeModel.to_kb writes it), the slots of its frames, and of the F/T
# envelope (kb/diagnosis_envelope.kb, campaign.envelope_kb): these files are
# data too (kb.load.load_data_file), never consulted.
MODEL_FACTS = frozenset({("diagnosis_model_info", 2), ("diagnosis_feature", 2), ("diagnosis_node", 2),
                         ("diagnosis_rule", 3)})
MODEL_FRAME_SLOTS = frozenset({"isa", "description", "root", "classes", "diagnosis", "confidence", "support",
                               "test", "if_true", "if_false"})
ENVELOPE_FACTS = frozenset({("ft_envelope", 5)})
# A file that defines these alone is data: never consulted again (planner).
DATA_FACTS = SITUATION_FACTS | MODEL_FACTS | ENVELOPE_FACTS


_CODE = [KB_DIR, KB_DIR.parent / "lang"]


def _code_digest() -> bytes:
    """Size and time of the modules that read the kb (a changed reader invalidates what was kept)."""
    h = content_hash()
    for folder in _CODE:
        for p in sorted(folder.rglob("*.py")):
            st = p.stat()
            h.update(f"{p.relative_to(folder)}:{st.st_size}:{st.st_mtime_ns};".encode())
    return h.digest()


def kb_digest(engine: Any, salt: bytes, inert: frozenset = frozenset()) -> Any:
    """A digest (a hash object of lang.digest, salted) of what the engine's
    clauses came from -- the library and every consulted file -- and of the
    code that reads them, or None when a clause did not come from a file. A
    file of facts of `inert` predicates only (no rule, no directive: a
    situation's facts, say) is left out."""
    from recall.lang.library import _library_text

    h = content_hash(salt)
    h.update(_code_digest())
    for source in engine.loaded_files:
        if source == "library":
            h.update(b"library\0" + _library_text().encode("utf-8", "surrogatepass"))
            continue
        try:
            data = Path(source).read_bytes()
        except OSError:
            return None
        if inert and b":-" not in data and set(engine.loaded_files[source]) <= inert:
            continue
        h.update(source.encode("utf-8", "surrogatepass") + b"\0" + content_hash(data).digest())
    return h


