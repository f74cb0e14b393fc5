"""Clauses compiled to Python functions.

For each consulted clause we generate a straight-line function that unifies
the head with a call's arguments and returns the continuation holding the
body goals -- the same work `_unify_head` and `build` do by walking the
compiled term, without the walk. This is what gets naive reverse from about
250K to well over 500K LIPS in CPython.

  fn(args, trail, unify, nxt, height) -> continuation, or False

On False the caller undoes the trail. Clauses with very large terms keep the
generic path (see `eligible`).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .compile import Clause, CStruct, Local
from .parse_cache import compile_source, current_text_key
from .terms import Atom, Goal, Struct, Var

MAX_NODES = 120


def _size(p: Any, cap: int) -> int:
    """Nodes of a compiled term, counting stops past `cap` (a term can be 10^6 deep)."""
    total = 0
    stack = [p]
    while stack and total <= cap:
        x = stack.pop()
        total += 1
        if type(x) is CStruct:
            stack.extend(x.args)
    return total


def eligible(clause: Clause) -> bool:
    head = clause.head
    total = _size(head, MAX_NODES) if type(head) is CStruct else 1
    if type(head) is Struct:
        total += len(head.args)
    for g in clause.body:
        if total > MAX_NODES:
            break
        total += _size(g, MAX_NODES)
    return total <= MAX_NODES


class _Gen:
    def __init__(self, engine: Any = None) -> None:
        self.engine = engine
        self.lines: list[str] = []
        self.consts: dict[str, Any] = {"Var": Var, "Struct": Struct, "Goal": Goal, "new": object.__new__}
        self.seen: set[int] = set()
        self.tmp = 0
        self.failure = "return False"       # what a head that does not match does (codegen_loop's differs)
        self.push = "trail.append"          # how a binding is trailed (codegen_loop's: a local)

    def const(self, value: Any) -> str:
        name = f"K{len(self.consts)}"
        self.consts[name] = value
        return name

    def fresh(self) -> str:
        self.tmp += 1
        return f"t{self.tmp}"

    def emit(self, indent: int, line: str) -> None:
        self.lines.append("    " * indent + line)

    def deref(self, indent: int, x: str) -> None:
        self.emit(indent, f"while type({x}) is Var:")
        self.emit(indent + 1, f"r = {x}.ref")
        self.emit(indent + 1, "if r is None: break")
        self.emit(indent + 1, f"{x} = r")

    # Build expressions: first occurrences of locals become fresh variables,
    # declared before the expression by `declare_fresh`.
    def declare_fresh(self, indent: int, p: Any) -> None:
        if type(p) is Local:
            if p.i not in self.seen:
                self.seen.add(p.i)
                self.emit(indent, f"v{p.i} = new(Var); v{p.i}.ref = None")
        elif type(p) is CStruct:
            for a in p.args:
                self.declare_fresh(indent, a)

    # Terms are built by statements into temporaries: object.__new__ plus slot
    # stores is cheaper in CPython than calling a Python-level __init__.
    def build(self, indent: int, p: Any) -> str:
        """Emit code building `p`; returns the expression that holds it."""
        if type(p) is Local:
            return f"v{p.i}"
        if type(p) is CStruct:
            args = [self.build(indent, a) for a in p.args]
            t = self.fresh()
            self.emit(indent, f"{t} = new(Struct); {t}.name = {p.name!r}; {t}.args = ({', '.join(args)},)")
            return t
        return self.const(p)

    def build_goal(self, indent: int, p: Any) -> str:
        """A body goal: a Goal carrying its predicate's table entry."""
        if type(p) is CStruct and self.engine is not None:
            entry = self.const(self.engine.entry_for((p.name, len(p.args))))
            args = [self.build(indent, a) for a in p.args]
            t = self.fresh()
            self.emit(indent, f"{t} = new(Goal); {t}.name = {p.name!r}; {t}.args = ({', '.join(args)},); "
                              f"{t}.entry = {entry}")
            return t
        return self.build(indent, p)

    def unify_value(self, indent: int, p: Any, value: str, name: str | None = None) -> None:
        """Code that unifies pattern `p` with the term `value` (an argument of
        the call or of a compound): a variable's first occurrence just names
        it; anything else is dereferenced into `name` (default a fresh
        temporary) and unified."""
        if type(p) is Local and p.i not in self.seen:
            self.seen.add(p.i)
            self.emit(indent, f"v{p.i} = {value}")
            return
        x = name or self.fresh()
        self.emit(indent, f"{x} = {value}")
        self.deref(indent, x)
        self.unify_code(indent, p, x)

    def unify_code(self, indent: int, p: Any, x: str) -> None:
        """Code that unifies pattern `p` with the dereferenced value in `x`."""
        tp = type(p)
        if tp is Local:
            if p.i in self.seen:
                self.emit(indent, f"if not unify(v{p.i}, {x}): {self.failure}")
            else:
                self.seen.add(p.i)
                self.emit(indent, f"v{p.i} = {x}")
            return
        if tp is CStruct:
            saved = set(self.seen)
            self.emit(indent, f"if type({x}) is Var:")
            self.declare_fresh(indent + 1, p)
            self.emit(indent + 1, f"{x}.ref = {self.build(indent + 1, p)}")
            self.emit(indent + 1, f"{self.push}({x})")
            after_build = self.seen
            self.seen = saved
            n = len(p.args)
            self.emit(indent, f"elif type({x}) is Struct and {x}.name == {p.name!r} and len({x}.args) == {n}:")
            xa = self.fresh()
            self.emit(indent + 1, f"{xa} = {x}.args")
            for k, arg in enumerate(p.args):
                self.unify_value(indent + 1, arg, f"{xa}[{k}]")
            self.emit(indent, f"else: {self.failure}")
            assert self.seen == after_build
            return
        c = self.const(p)
        if tp is Atom:
            self.emit(indent, f"if {x} is not {c}:")
            self.emit(indent + 1, f"if type({x}) is Var:")
            self.emit(indent + 2, f"{x}.ref = {c}; {self.push}({x})")
            self.emit(indent + 1, f"else: {self.failure}")
            return
        if tp is int or tp is float:
            self.emit(indent, f"if type({x}) is Var:")
            self.emit(indent + 1, f"{x}.ref = {c}; {self.push}({x})")
            self.emit(indent, f"elif type({x}) is not {tp.__name__} or {x} != {c}: {self.failure}")
            return
        # Ground compound terms, strings: general unification.
        self.emit(indent, f"if not unify({c}, {x}): {self.failure}")


def deferred(clause: Clause, engine: Any = None, key: str | None = None) -> Callable | None:
    """The clause's function, generated on its first call (most consulted
    clauses are never called in one run: loading the kb need not pay for
    them); None when the clause keeps the generic path. `key`: the text its
    code is kept with (default: the one being consulted; lang.snapshot
    passes the one a restored clause was consulted from)."""
    if not eligible(clause):
        return None
    return on_first_call(clause, engine, key)


def on_first_call(clause: Clause, engine: Any = None, key: str | None = None) -> Callable:
    """deferred() for a clause known to be eligible (lang.snapshot's: it was
    when the snapshot was written, by this same code)."""
    if key is None:
        key = current_text_key()

    def first_call(args: tuple, trail: list, unify: Callable, nxt: Any, height: int) -> Any:
        fn = clause.fn = generate(clause, engine, key)
        return fn(args, trail, unify, nxt, height)
    first_call.text_key = key           # type: ignore[attr-defined]
    return first_call


def generate(clause: Clause, engine: Any = None, key: str | None = None) -> Callable | None:
    if not eligible(clause):
        return None
    g = _Gen(engine)
    g.emit(0, "def clause_fn(args, trail, unify, nxt, height):")
    head = clause.head
    if type(head) in (CStruct, Struct):
        for k, p in enumerate(head.args):
            g.unify_value(1, p, f"args[{k}]", f"a{k}")
    cont = "nxt"
    for goal in clause.body:
        g.declare_fresh(1, goal)
    goals = [g.build_goal(1, goal) for goal in clause.body]
    for goal in reversed(goals):
        cont = f"({goal}, height, {cont})"
    g.emit(1, f"return {cont}")
    fn = define(g, "clause_fn", f"<clause {clause.source}:{clause.line}>", key)
    fn.text_key = key
    return fn


def define(g: _Gen, name: str, filename: str, key: str | None) -> Callable:
    """The function `name` that `g`'s lines define, its code kept with the
    text `key` (parse_cache.compile_source: compiled here, or read back
    verified)."""
    source = "\n".join(g.lines)
    namespace = dict(g.consts)
    exec(compile_source(source, filename, key), namespace)
    fn = namespace[name]
    fn.source = source
    return fn
