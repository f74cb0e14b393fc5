"""Glue from the kb to the simulator: layout facts and op expansions as tuples.

sim/ takes plain Python data only; this module asks the engine and converts
terms: atoms -> str, numbers as they are, compound terms -> flat tuples
``(functor, arg, ...)`` (nested for move targets).
"""
from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

from recall.lang import Engine
from recall.lang.terms import to_python

KB_DIR = Path(__file__).resolve().parent
CELL_FILES = ("cell_layout.kb", "expansions.kb")


class ExpansionError(LookupError):
    """A task operation the kb has no expansion for."""


def make_engine(files: Iterable[str] = CELL_FILES) -> Engine:
    e = Engine()
    for f in files:
        e.consult_file(str(KB_DIR / f))
    return e


def as_tuple(v: Any) -> Any:
    """Converted term -> the tuple form sim expects."""
    if isinstance(v, tuple) and len(v) == 2 and isinstance(v[0], str) and isinstance(v[1], list):
        return (v[0], *(as_tuple(a) for a in v[1]))
    if isinstance(v, list):
        return [as_tuple(a) for a in v]
    return v


def layout_facts(engine: Engine) -> list[tuple]:
    """Every fact of the predicates that cell_layout.kb declares."""
    preds = [(to_python(s["N"]), to_python(s["A"])) for s in engine.solve_text("layout_predicate(N, A)")]
    facts: list[tuple] = []
    for name, arity in preds:
        vars_ = [f"X{i}" for i in range(arity)]
        for sol in engine.solve_text(f"{name}({', '.join(vars_)})"):
            facts.append((name, *(as_tuple(to_python(sol[v])) for v in vars_)))
    return facts


def expand(engine: Engine, op_text: str) -> list[tuple]:
    """Elementary operations of one task operation (first expansion found)."""
    for sol in engine.solve_text(f"expansion({op_text}, L)"):
        ops = as_tuple(to_python(sol["L"]))
        return [op if isinstance(op, tuple) else (op,) for op in ops]
    raise ExpansionError(f"no expansion for {op_text}")
