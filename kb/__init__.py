"""The knowledge of the assembly cell and its products, and the reasoning over it.

`default_kb_files()` lists the shipped .kb files in load order (the REPL and
`recall plan` load them): the cell's knowledge, then every product file in
kb/products/ (a product and its problems are data: adding one is adding
files there -- the product, its problem, the devices it brings and its
layout; docs/new_product.md); `kb.planner` is the nominal planner, whose
`load_engine` checks every product as the kb loads (kb.product_check).
"""
from __future__ import annotations

from pathlib import Path

KB_DIR = Path(__file__).resolve().parent

DEFAULT_KB = (
    "vocabulary.kb",    # fluent/1 and static/1 (declares the fluents: load first)
    "taxonomy.kb",      # entity classes (frames)
    "cell.kb",          # the cell's resources and static facts
    "cell_layout.kb",   # poses and shapes for the simulator
    "expansions.kb",    # task operation -> elementary operations
    "operators.kb",     # the 14 task-level operators, fluent/1, static/1
    "op_taxonomy.kb",   # Fig. 6
    "planning.kb",      # cost_estimate/3, equivalent_states/2
    "problems.kb",      # initial_state/2, goal_state/2
    "product_checks.kb",  # product_problem/2: what makes a product unusable (kb.product_check)
)
PRODUCTS_DIR = KB_DIR / "products"    # one .kb file per product and its problems


def default_kb_files() -> list[str]:
    """The shipped kb, absolute paths, in load order: the cell, then the products."""
    return [str(KB_DIR / name) for name in DEFAULT_KB] + sorted(str(p) for p in PRODUCTS_DIR.glob("*.kb"))


def install(engine) -> None:
    """Builtins the kb files need, for an engine that lacks them:
    declare_fluent(Name/Arity) (or a list of them) -- calls to Name/Arity are
    answered from engine.state. Call before consulting default_kb_files()."""
    from recall.lang.terms import Atom, Struct, deref, to_list

    if ("declare_fluent", 1) in engine.table:
        return

    @engine.det("declare_fluent", 1)
    def _declare(e, a):
        t = deref(a[0])
        items = to_list(t)
        for spec in (items if items is not None else [t]):
            spec = deref(spec)
            if not (type(spec) is Struct and spec.name == "/" and len(spec.args) == 2):
                from recall.lang.engine import type_error
                raise type_error("predicate_indicator", spec)
            name, arity = deref(spec.args[0]), deref(spec.args[1])
            if type(name) is not Atom or not isinstance(arity, int):
                from recall.lang.engine import type_error
                raise type_error("predicate_indicator", spec)
            e.declare_fluent(name.name, arity)
        return True
