"""Builtin predicates written in Python, one module per family.

Deterministic builtins take `(engine, args)` and return True or False.
Nondeterministic ones are generators: each `yield True` is a solution whose
bindings the engine undoes before resuming the generator (`yield LAST` for
a last solution that leaves no choicepoint). Each family module registers
its predicates in its own `BUILTINS` table; `TABLE` merges them, and a
predicate registered twice fails here, at import.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..dispatch import CONTROL
from . import arith, atoms, control, db, flags, lists, streams, terms
from .db import body_term
from .registry import merge
from .terms import compare_terms, sort_key

if TYPE_CHECKING:
    from ..machine import Machine

FAMILIES = (terms, arith, atoms, lists, db, control, streams, flags)

TABLE = merge((family.BUILTINS for family in FAMILIES), reserved=CONTROL)

# The names other layers import from here.
__all__ = ["TABLE", "install", "compare_terms", "sort_key", "body_term"]


def install(e: Machine) -> None:
    from ..streams import table
    for key, (kind, fn) in TABLE.items():
        e.set_entry(key, kind, fn)
    table(e)
