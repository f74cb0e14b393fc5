"""Prolog terms as small Python objects.

Atoms are interned so identity comparison is enough in the hot paths; integers
and floats are plain Python numbers (never `bool`); compound terms are
`Struct(name, args)` with a tuple of arguments. Variables bind in place and the
engine undoes bindings through its trail, which is what makes backtracking
cheap.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any


class Atom:
    __slots__ = ("name", "__weakref__")
    _table: dict[str, Atom] = {}

    def __new__(cls, name: str) -> Atom:
        atom = cls._table.get(name)
        if atom is None:
            atom = object.__new__(cls)
            atom.name = name
            cls._table[name] = atom
        return atom

    def __repr__(self) -> str:
        return f"Atom({self.name!r})"

    def __reduce__(self):
        return (_nil, ()) if self is NIL else (Atom, (self.name,))


class Var:
    """A logic variable; `ref` is None while unbound. Source names live in the
    reader's variable maps, not here: creating variables is on the hot path."""

    __slots__ = ("ref",)

    def __init__(self, name: str | None = None) -> None:
        self.ref: Term | None = None

    def __repr__(self) -> str:
        return f"Var({hex(id(self))})"


class Struct:
    """A compound term. Equality and hashing are structural (after deref) so
    ground terms can live in sets and dicts, which the planner's states need."""

    __slots__ = ("name", "args")

    def __init__(self, name: str, args: tuple) -> None:
        self.name = name
        self.args = args

    @property
    def arity(self) -> int:
        return len(self.args)

    @property
    def key(self) -> tuple[str, int]:
        return (self.name, len(self.args))

    def __repr__(self) -> str:
        return f"Struct({self.name!r}, {self.args!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Struct) and term_equal(self, other)

    def __hash__(self) -> int:
        # For ground terms (what sets and dicts of terms hold: planning states)
        # this agrees with __eq__; a term with bound variables must be
        # resolve()d before it is used as a key. Not cached: creating terms is
        # the engine's hot path, hashing is not.
        return hash((self.name, self.args))


class Goal(Struct):
    """A body goal built by generated clause code, carrying the engine table
    entry of its predicate so the call needs no lookup. Only ever the goal of
    a continuation; everywhere else it is an ordinary compound term."""

    __slots__ = ("entry",)

    def __init__(self, name: str, args: tuple, entry: Any) -> None:
        self.name = name
        self.args = args
        self.entry = entry


class PString:
    """A Prolog string object ("text" with SWI-Prolog's default flags)."""

    __slots__ = ("value",)

    def __init__(self, value: str) -> None:
        self.value = value

    def __eq__(self, other: object) -> bool:
        return isinstance(other, PString) and other.value == self.value

    def __hash__(self) -> int:
        return hash(("$str", self.value))

    def __repr__(self) -> str:
        return f"PString({self.value!r})"


Term = Atom | Var | Struct | PString | int | float

# The empty list is a reserved symbol distinct from the quoted atom '[]', as in
# SWI-Prolog 7 and later: it is an Atom named "[]" that is not in the table.
NIL = object.__new__(Atom)
NIL.name = "[]"


def _nil() -> Atom:
    return NIL
TRUE = Atom("true")
FALSE = Atom("false")
FAIL = Atom("fail")
EMPTY_BLOCK = Atom("{}")
DOT = "."


def deref(t: Any) -> Any:
    while type(t) is Var:
        ref = t.ref
        if ref is None:
            return t
        t = ref
    return t


def mklist(items: Iterable[Any], tail: Any = NIL) -> Any:
    result = tail
    for item in reversed(list(items)):
        result = Struct(DOT, (item, result))
    return result


def list_items(t: Any) -> tuple[list[Any], Any]:
    """Split a (partial) list into its elements and its dereferenced tail."""
    items: list[Any] = []
    t = deref(t)
    while type(t) is Struct and t.name == DOT and len(t.args) == 2:
        items.append(t.args[0])
        t = deref(t.args[1])
    return items, t


def to_list(t: Any) -> list[Any] | None:
    """The elements of a proper list, or None if `t` is not one."""
    items, tail = list_items(t)
    return items if tail is NIL else None


def is_callable(t: Any) -> bool:
    return type(t) is Atom or type(t) is Struct


def is_atomic(t: Any) -> bool:
    return type(t) in (Atom, int, float, PString)


def term_equal(a: Any, b: Any) -> bool:
    """Structural identity (==/2) without recursion on the Python stack."""
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        x = deref(x)
        y = deref(y)
        if x is y:
            continue
        tx = type(x)
        if tx is not type(y):
            return False
        if tx is Struct:
            if x.name != y.name or len(x.args) != len(y.args):
                return False
            stack.extend(zip(x.args, y.args))
        elif tx is Var or tx is Atom:
            return False
        elif x != y:
            return False
    return True


def variables_of(t: Any) -> list[Var]:
    """Distinct unbound variables of `t` in depth-first, left-to-right order."""
    seen: set[int] = set()
    out: list[Var] = []
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            if id(x) not in seen:
                seen.add(id(x))
                out.append(x)
        elif type(x) is Struct:
            stack.extend(reversed(x.args))
    return out


def count_variables(t: Any, counts: dict[int, int] | None = None) -> dict[int, int]:
    """How often each unbound variable occurs in `t` (by id)."""
    counts = {} if counts is None else counts
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            counts[id(x)] = counts.get(id(x), 0) + 1
        elif type(x) is Struct:
            stack.extend(x.args)
    return counts


def is_ground(t: Any) -> bool:
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if type(x) is Var:
            return False
        if type(x) is Struct:
            stack.extend(x.args)
    return True


def rebuild(t: Any, on_var: Any, combine: Any = None) -> Any:
    """A copy of `t` with bound variables replaced by their values and each
    unbound one by `on_var(var)`; `combine(node, args)` builds each compound
    from its rebuilt arguments (default: a new Struct). Iterative: lists can
    be millions long."""
    t = deref(t)
    if type(t) is Var:
        return on_var(t)
    if type(t) is not Struct:
        return t
    work: list[Any] = [(t, False)]
    results: list[Any] = []
    while work:
        node, done = work.pop()
        if done:
            n = len(node.args)
            args = tuple(results[-n:])
            del results[-n:]
            results.append(Struct(node.name, args) if combine is None else combine(node, args))
            continue
        node = deref(node)
        if type(node) is Struct:
            work.append((node, True))
            for arg in reversed(node.args):
                work.append((arg, False))
        elif type(node) is Var:
            results.append(on_var(node))
        else:
            results.append(node)
    return results[0]


def substitute(t: Any, mapping: dict[int, Any]) -> Any:
    """`t` with each unbound variable replaced by mapping[id(var)] where it has one."""
    return rebuild(t, lambda v: mapping.get(id(v), v))


def resolve(t: Any) -> Any:
    """A copy of `t` with every bound variable replaced by its value, so the
    result no longer depends on the trail (used for answers and stored facts)."""
    return rebuild(t, lambda v: v)


def to_python(t: Any) -> Any:
    """Plain Python data for other layers: atoms -> str, lists -> list,
    strings -> str, compound -> (name, [args]), unbound variables -> None."""
    t = deref(t)
    if type(t) is Atom:
        return t.name
    if type(t) in (int, float):
        return t
    if type(t) is PString:
        return t.value
    if type(t) is Var:
        return None
    items = to_list(t)
    if items is not None:
        return [to_python(x) for x in items]
    return (t.name, [to_python(a) for a in t.args])


def from_python(value: Any) -> Any:
    """The inverse of `to_python` for str/int/float/list/tuple data."""
    if isinstance(value, bool):
        return Atom("true" if value else "false")
    if isinstance(value, (int, float)):
        return value
    if isinstance(value, str):
        return Atom(value)
    if isinstance(value, list):
        return mklist([from_python(v) for v in value])
    if isinstance(value, tuple) and len(value) == 2 and isinstance(value[0], str):
        return Struct(value[0], tuple(from_python(v) for v in value[1]))
    if isinstance(value, (Atom, Struct, PString, Var)):
        return value
    raise TypeError(f"cannot convert {value!r} to a term")


def iter_conj(t: Any) -> Iterator[Any]:
    """The goals of a `,`-conjunction, left to right."""
    t = deref(t)
    while type(t) is Struct and t.name == "," and len(t.args) == 2:
        yield t.args[0]
        t = deref(t.args[1])
    yield t
