"""Shared setup of the supervisor tests: one engine and cell layout, the
shipped situations as (plan prefix, fault) runs."""
from __future__ import annotations

from functools import lru_cache

from recall.repl.cell_wiring import CellWiring
from recall.repl.cmd_demo import situation_runs


@lru_cache(maxsize=1)
def wiring() -> CellWiring:
    return CellWiring()


@lru_cache(maxsize=1)
def runs() -> dict[str, tuple[list, str]]:
    return {name: (prefix, fault) for name, prefix, fault in situation_runs()}


def cell(faults: list[str], seed: int = 1, plan: list | None = None):
    from recall.lang import writeq
    from recall.repl.cell_wiring import plan_names
    w = wiring()
    names = plan_names([writeq(op) for op in plan]) if plan else None
    return w.cell(w.faults(faults, "cranfield", names), seed)
