"""The knowledge of the assembly cell and its products, and the reasoning over it.

The `.kb` files here are the knowledge (data: the cell, the operators, the
taxonomy, the products); the Python is in four wings over a floor:

  planning/     the domain, grounding, the ground task, search, estimates, PDDL
  episodes/     situations, learning (generalize, abstract, features,
                cluster), the store, recovery (the paper's sections 3-4)
  diagnosis/    monitoring, the monitored dispatcher, the learned model
  supervision/  the supervisor loop, campaigns, demonstrators

  floor: load (the one loader), state, conditions, operators, cell_data,
  product_check

Imports run one way: supervision -> episodes, diagnosis -> planning -> floor.
This door names the floor's entry points.
"""
from __future__ import annotations

from collections.abc import Callable
from importlib import import_module
from typing import Any

from recall.kb.load import (
    DEFAULT_KB,
    KB_DIR,
    PRODUCTS_DIR,
    SITUATION_FACTS,
    SituationFileError,
    add_shipped_model,
    default_kb_files,
    install,
    load_engine,
    load_situation,
)

__all__ = ["DEFAULT_KB", "KB_DIR", "PRODUCTS_DIR", "SITUATION_FACTS", "SituationFileError", "add_shipped_model",
           "default_kb_files",
           "install", "load_engine", "load_situation", "wing_door"]


def wing_door(package: str, entries: dict[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """`__getattr__` and `__dir__` for a wing's door (PEP 562): each entry
    point is imported from its room when first asked for, so that a command
    pays only for the rooms it uses (the diagnosis wing's model brings
    scikit-learn; the supervisor does not need it to dispatch)."""
    def __getattr__(name: str) -> Any:
        room = entries.get(name)
        if room is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(import_module(f"{package}.{room}"), name)

    def __dir__() -> list[str]:
        return sorted(entries)

    return __getattr__, __dir__


_ENTRIES = {
    "ExpansionError": "cell_data", "expand": "cell_data", "layout_facts": "cell_data", "make_engine": "cell_data",
    "parse_op": "cell_data", "OperatorError": "operators", "ProductError": "product_check", "check": "product_check",
}
__getattr__, __dir__ = wing_door(__name__, _ENTRIES)
