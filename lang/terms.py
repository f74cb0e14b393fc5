"""Prolog terms as small Python objects.

Atoms are interned so identity comparison is enough in the hot paths; integers
and floats are plain Python numbers (never `bool`); compound terms are
`Struct(name, args)` with a tuple of arguments. Variables bind in place and the
engine undoes bindings through its trail, which is what makes backtracking
cheap.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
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


def _functor_text(t: Struct) -> str:
    return f"{t.name}/{len(t.args)}"


# How a term too deep for repr() is shown: its functor until the writer, which
# sits above this module, installs writeq here at import (set_deep_text).
deep_text: Callable[[Struct], str] = _functor_text


def set_deep_text(text: Callable[[Struct], str]) -> None:
    global deep_text
    deep_text = text


class Struct:
    """A compound term. Equality and hashing are structural (after deref) so
    ground terms can live in sets and dicts, which the planner's states need."""

    __slots__ = ("name", "args")

    def __init__(self, name: str, args: tuple) -> None:
        self.name = name
        self.args = args

    def __reduce__(self) -> tuple:
        # A call to Struct from the unpickler instead of object.__new__ and a
        # slot-state dict per term: a warm consult of 10^5 facts unpickles
        # 3 * 10^5 of them (0.39 s -> 0.23 s). A Goal pickles as the
        # ordinary compound it is outside a continuation.
        return (Struct, (self.name, self.args))

    @property
    def arity(self) -> int:
        return len(self.args)

    @property
    def key(self) -> tuple[str, int]:
        return (self.name, len(self.args))

    def __repr__(self) -> str:
        try:
            return f"Struct({self.name!r}, {self.args!r})"
        except RecursionError:       # deep: the writer's text, which does not recurse
            return f"Struct({deep_text(self)[:200]}...)"

    def __eq__(self, other: object) -> bool:
        # ==/2. Sets and dicts of ground facts compare here on every hash
        # hit: atoms are interned and numbers compare by type and value, so
        # only a compound or variable argument needs the general walk.
        if self is other:
            return True
        if not isinstance(other, Struct) or self.name != other.name or len(self.args) != len(other.args):
            return False
        for x, y in zip(self.args, other.args):
            if x is y:
                continue
            tx, ty = type(x), type(y)
            if tx is Atom and ty is Atom:
                return False
            if tx is Var or ty is Var or tx is float or isinstance(x, Struct) or isinstance(y, Struct):
                if not term_equal(x, y):
                    return False
            elif tx is not ty or x != y:
                return False
        return True

    def __hash__(self) -> int:
        # For ground terms (what sets and dicts of terms hold: planning states)
        # this agrees with __eq__; a term with bound variables must be
        # resolve()d before it is used as a key. Not cached: creating terms is
        # the engine's hot path, hashing is not. Tuple hashing recurses; a
        # deep or cyclic term is hashed by an iterative walk instead.
        try:
            return hash((self.name, self.args))
        except RecursionError:
            return term_hash(self)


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
    """Split a (partial) list into its elements and its dereferenced tail.
    A cyclic list ends at the cell where it meets itself, a tail that is
    neither [] nor a variable, so callers report it as not a list."""
    items: list[Any] = []
    t = deref(t)
    mark = t            # Brent's cycle check: `mark` jumps ahead at powers of two
    power = 1
    steps = 0
    while type(t) is Struct and t.name == DOT and len(t.args) == 2:
        items.append(t.args[0])
        t = deref(t.args[1])
        if t is mark:
            return items, t
        steps += 1
        if steps == power:
            mark = t
            power <<= 1
            steps = 0
    return items, t


def to_list(t: Any) -> list[Any] | None:
    """The elements of a proper list, or None if `t` is not one."""
    items, tail = list_items(t)
    return items if tail is NIL else None


def is_callable(t: Any) -> bool:
    return type(t) is Atom or type(t) is Struct


def is_atomic(t: Any) -> bool:
    return type(t) in (Atom, int, float, PString)


# ---------------------------------------------------------------------------
# Walks over terms. Each is a loop over an explicit stack. The common case
# runs as a plain walk; one that goes on past SAFE_STEPS nodes -- a huge term,
# or a cyclic one (a rational tree: unification has no occurs check) -- is
# redone or continued in a mode that remembers the compounds it has seen, so
# it terminates on cyclic terms and visits a shared subterm once.

SAFE_STEPS = 200_000

_ORDER = {Var: 0, float: 1, int: 1, PString: 2, Atom: 3, Struct: 5, Goal: 5}   # as SWI-Prolog 9 orders them


class CyclicTermError(ValueError):
    """A cyclic term where a finite one is required (a clause to store)."""


def compare_terms(a: Any, b: Any) -> int:
    """The standard order of terms: -1, 0 or 1."""
    result = _compare(a, b, None)
    if result is None:
        result = _compare(a, b, {})
    return result


def term_equal(a: Any, b: Any) -> bool:
    """Structural identity (==/2)."""
    result = _compare(a, b, None, True)
    if result is None:
        result = _compare(a, b, {}, True)
    return result == 0


def _compare(a: Any, b: Any, links: dict[int, Any] | None, eq: bool = False) -> int | None:
    """Compare depth-first, left to right. With `links` (after SAFE_STEPS
    nodes, None is returned and the caller starts over with links) each pair
    of compounds being compared is linked, the first to the second, as
    SWI-Prolog does: meeting the first again means meeting the second, so a
    cycle compares equal to itself and the walk ends -- with SWI's results."""
    stack = [(a, b)]
    steps = 0
    while stack:
        x, y = stack.pop()
        x = deref(x)
        y = deref(y)
        if links is not None:
            while type(x) is Struct and id(x) in links:
                x = links[id(x)]
            while type(y) is Struct and id(y) in links:
                y = links[id(y)]
        if x is y:
            continue
        tx = type(x)
        ty = type(y)
        if eq and tx is not ty:
            if not (tx in (Struct, Goal) and ty in (Struct, Goal)):
                return 1
        ox, oy = _ORDER[tx], _ORDER[ty]
        if ox != oy:
            return -1 if ox < oy else 1
        if ox == 1:
            if x != y:
                return -1 if x < y else 1
            if tx is not ty:
                return -1 if tx is float else 1
            continue
        if tx is Var:
            return -1 if id(x) < id(y) else 1
        if tx is Atom:
            return -1 if x.name < y.name else 1
        if tx is PString:
            if x.value != y.value:
                return -1 if x.value < y.value else 1
            continue
        xa = x.args
        ya = y.args
        if len(xa) != len(ya):
            return -1 if len(xa) < len(ya) else 1
        if x.name != y.name:
            return -1 if x.name < y.name else 1
        if links is None:
            steps += 1
            if steps > SAFE_STEPS:
                return None
        else:
            links[id(x)] = y
        for i in range(len(xa) - 1, -1, -1):
            stack.append((xa[i], ya[i]))
    return 0


def _walk(t: Any, on_var: Any, tree: bool = False) -> bool:
    """Call on_var(v) for each unbound variable occurrence, depth-first, left
    to right; on_var returning True stops the walk, and the result says
    whether it was stopped. Past SAFE_STEPS nodes a compound met again is not
    walked again -- unless `tree` (every occurrence counts) and the term is
    finite, when the plain walk goes on."""
    stack = [t]
    steps = 0
    seen: set[int] | None = None
    while stack:
        x = stack.pop()
        while type(x) is Var:
            r = x.ref
            if r is None:
                break
            x = r
        if type(x) is Var:
            if on_var(x):
                return True
        elif type(x) is Struct or type(x) is Goal:
            if seen is None:
                steps += 1
                if steps > SAFE_STEPS:
                    if tree and is_acyclic(t):
                        steps = -(1 << 62)
                    else:
                        seen = set()
            elif id(x) in seen:
                continue
            else:
                seen.add(id(x))
            args = x.args
            if len(args) == 1:
                stack.append(args[0])
            else:
                stack.extend(reversed(args))
    return False


def variables_of(t: Any) -> list[Var]:
    """Distinct unbound variables of `t` in depth-first, left-to-right order."""
    seen: set[int] = set()
    out: list[Var] = []

    def add(v: Var) -> bool:
        if id(v) not in seen:
            seen.add(id(v))
            out.append(v)
        return False
    _walk(t, add)
    return out


def count_variables(t: Any, counts: dict[int, int] | None = None) -> dict[int, int]:
    """How often each unbound variable occurs in `t` (by id; in a cyclic
    term, each compound's occurrences are counted once)."""
    counts = {} if counts is None else counts

    def add(v: Var) -> bool:
        counts[id(v)] = counts.get(id(v), 0) + 1
        return False
    _walk(t, add, tree=True)
    return counts


def is_ground(t: Any) -> bool:
    return not _walk(t, lambda v: True)


def is_acyclic(t: Any) -> bool:
    return not cycle_targets(t, first_only=True)


def cycle_targets(t: Any, first_only: bool = False) -> list[Any]:
    """The compounds of `t` that a cycle returns to, in order of discovery
    (none for a finite term): a depth-first walk that keeps the compounds on
    the current path and those already finished."""
    t = deref(t)
    if type(t) is not Struct or _finite_within(t, SAFE_STEPS):
        return []
    path: set[int] = set()
    done: set[int] = set()
    found: dict[int, Any] = {}
    stack: list[tuple[Any, bool]] = [(t, False)]
    while stack:
        x, leaving = stack.pop()
        if leaving:
            path.discard(id(x))
            done.add(id(x))
            continue
        x = deref(x)
        if type(x) is not Struct or id(x) in done:
            continue
        if id(x) in path:
            if id(x) not in found:
                found[id(x)] = x
                if first_only:
                    break
            continue
        path.add(id(x))
        stack.append((x, True))
        args = x.args
        for i in range(len(args) - 1, -1, -1):
            stack.append((args[i], False))
    return list(found.values())


def _finite_within(t: Any, budget: int) -> bool:
    """Whether the tree walk of `t` meets at most `budget` compounds (so it is
    finite: a cyclic term's walk never ends). No sets: cheap for small terms."""
    stack = [t]
    while stack:
        x = stack.pop()
        while type(x) is Var:
            r = x.ref
            if r is None:
                break
            x = r
        if type(x) is Struct or type(x) is Goal:
            budget -= 1
            if budget < 0:
                return False
            stack.extend(x.args)
    return True


def term_hash(t: Any) -> int:
    """A hash of a ground term that agrees with ==, by an iterative walk
    (cyclic terms hash by their finite unfolding to SAFE_STEPS nodes)."""
    h = 0x345678
    stack = [t]
    steps = 0
    while stack and steps < SAFE_STEPS:
        x = deref(stack.pop())
        steps += 1
        if type(x) is Struct or type(x) is Goal:
            h = (h * 1000003) ^ hash((x.name, len(x.args)))
            stack.extend(reversed(x.args))
        else:
            h = (h * 1000003) ^ hash(x)
        h &= 0xFFFFFFFFFFFFFFFF
    return h


def rebuild(t: Any, on_var: Any, combine: Any = None) -> Any:
    """A copy of `t` with bound variables replaced by their values and each
    unbound one by `on_var(var)`; `combine(node, args)` builds each compound
    from its rebuilt arguments (default: a new Struct). Iterative: lists can
    be millions long. Past SAFE_STEPS nodes it starts over in the mode that
    handles cycles (on_var must give the same answer for the same variable)."""
    t = deref(t)
    if type(t) is Var:
        return on_var(t)
    if type(t) is not Struct:
        return t
    work: list[Any] = [(t, False)]
    results: list[Any] = []
    steps = 0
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
            steps += 1
            if steps > SAFE_STEPS:
                return _rebuild_safe(t, on_var, combine, None)
            work.append((node, True))
            for arg in reversed(node.args):
                work.append((arg, False))
        elif type(node) is Var:
            results.append(on_var(node))
        else:
            results.append(node)
    return results[0]


def rebuild_cut(t: Any, cut: Any) -> Any:
    """A copy of `t` in which each compound s with a value `cut(s)` (not None)
    is replaced by that value (how a cyclic term is written as S_1 = ...)."""
    return _rebuild_safe(t, lambda v: v, None, cut)


def _rebuild_safe(t: Any, on_var: Any, combine: Any, cut: Any) -> Any:
    """rebuild() that remembers compounds: a shared one is copied once, and
    one met again inside itself (a cycle) becomes a fresh variable bound to
    its copy when the copy is complete -- the copy has the same cycle."""
    copies: dict[int, Any] = {}              # finished compounds
    open_: dict[int, Var | None] = {}        # compounds being copied -> the hole for a cycle
    work: list[Any] = [(t, False)]
    results: list[Any] = []
    while work:
        node, done = work.pop()
        if done:
            n = len(node.args)
            args = tuple(results[-n:])
            del results[-n:]
            new = Struct(node.name, args) if combine is None else combine(node, args)
            hole = open_.pop(id(node))
            if hole is not None:
                hole.ref = new       # not trailed: the binding is part of the new term
            copies[id(node)] = new
            results.append(new)
            continue
        node = deref(node)
        if type(node) is Struct:
            key = id(node)
            if cut is not None:
                replacement = cut(node)
                if replacement is not None:
                    results.append(replacement)
                    continue
            if key in copies:
                results.append(copies[key])
                continue
            if key in open_:
                if combine is not None:
                    raise CyclicTermError("cyclic term")
                hole = open_[key]
                if hole is None:
                    hole = open_[key] = Var()
                results.append(hole)
                continue
            open_[key] = None
            work.append((node, True))
            for arg in reversed(node.args):
                work.append((arg, False))
        elif type(node) is Var:
            results.append(on_var(node))
        else:
            results.append(node)
    return results[0]


def functor_key(t: Any) -> tuple[str, int]:
    """(name, arity) as the tables file a term: a compound's functor, an
    atom's name with arity 0, and the name (or "") with arity 0 for anything
    else (a number, a variable), which no predicate or fluent is keyed by."""
    t = deref(t)
    if type(t) is Struct:
        return (t.name, len(t.args))
    return (getattr(t, "name", ""), 0)


def copy_term(term: Any, mapping: dict[int, Var] | None = None) -> Any:
    """A copy with fresh variables (`mapping` may preset some: id -> term)."""
    m = mapping if mapping is not None else {}

    def fresh(v: Var) -> Any:
        new = m.get(id(v))
        if new is None:
            new = m[id(v)] = Var()
        return new
    return rebuild(term, fresh)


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
