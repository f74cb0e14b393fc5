"""The simulated Cranfield cell (Pymunk, top view). Knows nothing of lang/ or kb/:
the layout and the elementary ops arrive as plain Python data.

Names are imported lazily so that `recall --help` (which reads sim.faults for
the fault syntax) does not load Pymunk.
"""
from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "Cell": "cell", "UnknownOperation": "protocol", "RunReport": "executor", "TaskRecord": "executor",
    "run_task_ops": "executor", "FAULT_HELP": "faults", "Fault": "faults", "FaultSpecError": "faults",
    "parse_fault": "faults", "parse_faults": "faults", "CellLayout": "layout", "LayoutError": "layout",
    "Pose": "layout", "CellProtocol": "protocol", "Reading": "readings",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'sim' has no attribute {name!r}")
