"""Glue from the kb to the simulator: layout facts and op expansions as tuples.

sim/ takes plain Python data only; this module asks the engine and converts
terms: atoms -> str, numbers as they are, compound terms -> flat tuples
``(functor, arg, ...)`` (nested for move targets).

A plan is data, never code: a task operation is read as a ground term and
matched, as a term, against the templates of the `expansion/2` table (read
once from the kb by a fixed query). It is never pasted into a query nor
called as a goal, so an op written `halt(7)` or `repeat, fail` is only an
operation the table does not know.
"""
from __future__ import annotations

import weakref
from collections.abc import Iterable
from typing import Any

from recall.kb.load import load_engine
from recall.lang import Engine, PrologSyntaxError, RecallError, read_term, writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve, substitute, to_python, variables_of

CELL_FILES = ("cell_layout.kb", "expansions.kb")


class ExpansionError(RecallError, LookupError):
    """A task operation the kb has no expansion for, or one that is not a ground term."""


def make_engine(files: Iterable[str] | None = None, extra: Iterable[str] = ()) -> Engine:
    """An engine with the layout and the expansions: by default the whole
    shipped kb and then the `extra` files, since every product file adds its
    own mates, parts and devices to the cell's layout (and is checked as it
    loads); `files` (names in kb/) for the cell's files alone."""
    if files is None:
        return load_engine(list(extra))
    return load_engine(shipped=False, knowledge=list(files))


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


def parse_op(text: str, where: str = "<op>") -> Any:
    """A task operation written as text -> its ground term. `where` names the
    place (file:line) for the error message."""
    try:
        term, _ = read_term(text, source=where)
    except PrologSyntaxError as e:
        raise ExpansionError(f"{where}: not a task operation: {e.message} in {text.strip()!r}") from None
    if variables_of(term):
        raise ExpansionError(f"{where}: {text.strip()!r} is not ground: a plan names every argument")
    if type(term) not in (Atom, Struct):
        raise ExpansionError(f"{where}: {text.strip()!r} is not an operation")
    return term


def _match(pattern: Any, ground: Any, b: dict[int, Any]) -> bool:
    """One-way matching of a template against a ground term, binding into `b`."""
    stack = [(pattern, ground)]
    while stack:
        p, g = stack.pop()
        p = deref(p)
        if type(p) is Var:
            bound = b.get(id(p))
            if bound is None:
                b[id(p)] = g
            elif bound != g:
                return False
            continue
        if type(p) is Struct:
            if type(g) is not Struct or g.name != p.name or len(g.args) != len(p.args):
                return False
            stack.extend(zip(p.args, g.args))
            continue
        if type(p) is not type(g) or p != g:
            return False
    return True


class ExpansionTable:
    """The `expansion(TaskOp, ElementaryOps)` table of an engine, as data."""

    def __init__(self, engine: Engine) -> None:
        self.rows: list[tuple[Any, Any]] = []
        if ("expansion", 2) not in engine.preds:
            return
        t, ops = Var(), Var()
        for _ in engine.run(Struct("expansion", (t, ops))):
            self.rows.append((resolve(t), resolve(ops)))

    def expand(self, op: Any, where: str = "") -> list[tuple]:
        """Elementary operations of one ground task operation (text or term):
        those of the first template that matches it."""
        term = parse_op(op, where or "<op>") if isinstance(op, str) else deref(op)
        if variables_of(term):
            raise ExpansionError(f"{where + ': ' if where else ''}{writeq(term)} is not ground")
        for template, ops in self.rows:
            b: dict[int, Any] = {}
            if _match(template, term, b):
                out = as_tuple(to_python(substitute(ops, b)))
                return [o if isinstance(o, tuple) else (o,) for o in out]
        raise ExpansionError(f"{where + ': ' if where else ''}no expansion for {writeq(term)} "
                             "(not a task operation of kb/expansions.kb)")


_TABLES: weakref.WeakKeyDictionary[Engine, ExpansionTable] = weakref.WeakKeyDictionary()


def expansion_table(engine: Engine) -> ExpansionTable:
    """The engine's table, read once."""
    table = _TABLES.get(engine)
    if table is None:
        table = _TABLES[engine] = ExpansionTable(engine)
    return table


def expand(engine: Engine, op: Any, where: str = "") -> list[tuple]:
    """Elementary operations of one task operation (text or ground term)."""
    return expansion_table(engine).expand(op, where)
