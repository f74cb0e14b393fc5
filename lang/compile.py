"""Clauses in the database: variables become numbered slots so that calling a
clause allocates only the variables it actually needs.

A compiled term is either a ground term (shared, never copied), a `Local`
slot, or a `CStruct` whose arguments are compiled terms.  `build` makes a
fresh instance; `unify_head` matches a head against a goal, filling slots
directly with the goal's arguments instead of creating variables for them.
"""
from __future__ import annotations

from typing import Any

from .terms import SAFE_STEPS, Atom, CyclicTermError, Struct, Var, deref, functor_key, is_acyclic, rebuild


class Local:
    __slots__ = ("i",)

    def __init__(self, i: int) -> None:
        self.i = i

    def __repr__(self) -> str:
        return f"Local({self.i})"

    def __reduce__(self) -> tuple:
        return (local_slot, (self.i,))      # read back shared, as compiled (the clause cache)


SHARED_SLOTS = 256
_SLOTS = [Local(i) for i in range(SHARED_SLOTS)]


def local_slot(i: int) -> Local:
    """Slot `i`. A slot is never changed, so the first SHARED_SLOTS are one
    object each, shared by every clause: a compiled kb holds a few hundred
    instead of thousands, and the engine snapshot pickles each once (a
    restore makes 3,700 fewer objects)."""
    return _SLOTS[i] if i < SHARED_SLOTS else Local(i)


class CStruct:
    __slots__ = ("name", "args", "depth")

    def __init__(self, name: str, args: tuple, depth: int) -> None:
        self.name = name
        self.args = args
        self.depth = depth

    def __repr__(self) -> str:
        return f"CStruct({self.name!r}, {self.args!r})"


DEEP = 400   # compiled terms deeper than this are built without Python recursion


def compile_term(term: Any, slots: dict[int, int]) -> Any:
    """Replace variables by `Local` slots (numbered in `slots`, keyed by id).
    Ground subterms are kept as they are, so calls share them instead of
    copying. Iterative, because asserted facts can hold million-element lists."""
    return rebuild(term, lambda v: _slot(v, slots), _compiled)


def _compiled(node: Struct, args: tuple) -> Any:
    if any(type(a) in (Local, CStruct) for a in args):
        depth = 1 + max((a.depth for a in args if type(a) is CStruct), default=0)
        return CStruct(node.name, args, depth)
    if all(a is b for a, b in zip(args, node.args)):
        return node
    return Struct(node.name, args)


def _slot(v: Var, slots: dict[int, int]) -> Local:
    i = slots.get(id(v))
    if i is None:
        i = slots[id(v)] = len(slots)
    return local_slot(i)


def build(p: Any, frame: list) -> Any:
    t = type(p)
    if t is Local:
        v = frame[p.i]
        if v is None:
            v = frame[p.i] = Var()
        return v
    if t is CStruct:
        if p.depth > DEEP:
            return _build_deep(p, frame)
        return Struct(p.name, tuple([build(a, frame) for a in p.args]))
    return p


def _build_deep(p: CStruct, frame: list) -> Any:
    work: list[Any] = [(p, False)]
    results: list[Any] = []
    while work:
        node, done = work.pop()
        if done:
            n = len(node.args)
            args = tuple(results[-n:])
            del results[-n:]
            results.append(Struct(node.name, args))
        elif type(node) is CStruct:
            work.append((node, True))
            for arg in reversed(node.args):
                work.append((arg, False))
        elif type(node) is Local:
            v = frame[node.i]
            if v is None:
                v = frame[node.i] = Var()
            results.append(v)
        else:
            results.append(node)
    return results[0]


def decompile(p: Any, frame: list | None = None) -> Any:
    """A fresh term for a compiled one (clause/2, listing/1); pass one frame
    to decompile a clause's head and body with shared variables."""
    return build(p, frame if frame is not None else _Frame())


class _Frame(list):
    """A frame that grows on demand, for callers that do not know the slot count."""

    def __getitem__(self, i: int) -> Any:
        if i >= len(self):
            self.extend([None] * (i + 1 - len(self)))
        return list.__getitem__(self, i)

    def __setitem__(self, i: int, v: Any) -> None:
        if i >= len(self):
            self.extend([None] * (i + 1 - len(self)))
        list.__setitem__(self, i, v)


class Clause:
    __slots__ = ("head", "body", "nvars", "erased", "source", "line", "fn")

    def __init__(self, head: Any, body: tuple, nvars: int, source: str | None,
                 line: int | None) -> None:
        self.head = head          # compiled head (args are compiled terms)
        self.body = body          # tuple of compiled goals; () for facts
        self.nvars = nvars
        self.erased = False
        self.source = source
        self.line = line
        self.fn: Any = None       # generated code (lang.codegen), or None for the generic path


def flatten_conj(body: Any) -> list[Any]:
    out = []
    stack = [body]
    while stack:
        g = deref(stack.pop())
        if type(g) is Struct and g.name == "," and len(g.args) == 2:
            stack.append(g.args[1])
            stack.append(g.args[0])
        else:
            out.append(g)
    return out


CALL = "call"


def _ground_tree(t: Struct) -> bool:
    """Whether `t` is a tree of compounds, atoms, numbers and strings with no
    variable (bound or not), in at most SAFE_STEPS compounds: then it is
    finite, and compiles to itself. One walk, no sets: a fact file's clauses
    are all such, and checking for cycles, then copying, took 2/3 of loading."""
    budget = SAFE_STEPS
    stack = [t]
    pop, extend = stack.pop, stack.extend
    while stack:
        x = pop()
        tx = type(x)
        if tx is Struct:
            budget -= 1
            if budget < 0:
                return False
            extend(x.args)
        elif tx is Var or tx is Local or tx is CStruct or isinstance(x, Struct):
            return False
    return True


def compile_clause(term: Any, source: str | None = None, line: int | None = None) -> tuple[tuple[str, int], Clause]:
    term = deref(term)
    if type(term) is Struct and term.name != ":-" and _ground_tree(term):
        return (term.name, len(term.args)), Clause(term, (), 0, source, line)     # what the walk below gives
    if not is_acyclic(term):
        raise CyclicTermError("a clause cannot be a cyclic term")
    if type(term) is Struct and term.name == ":-" and len(term.args) == 2:
        head, body = deref(term.args[0]), deref(term.args[1])
    else:
        head, body = term, Atom("true")
    if type(head) is Var:
        raise TypeError("instantiation")
    if type(head) not in (Atom, Struct):
        raise ValueError("callable")
    slots: dict[int, int] = {}
    chead = compile_term(head, slots)
    goals = []
    for g in flatten_conj(body):
        if type(g) is Var:
            g = Struct(CALL, (g,))
        elif type(g) not in (Atom, Struct):
            raise ValueError("callable body")
        if g is TRUE_ATOM:
            continue
        goals.append(compile_term(g, slots))
    key = functor_key(head)
    return key, Clause(chead, tuple(goals), len(slots), source, line)


TRUE_ATOM = Atom("true")


def index_key(t: Any) -> Any:
    """The first-argument index key of a dereferenced term (None for a variable).

    Keys only narrow the candidates; head unification still decides. So a
    compound is keyed by its name alone (f/1 and f/2 may share a bucket) and
    1 and 1.0 share one -- cheaper to compute on every call than exact keys."""
    tt = type(t)
    if tt is Atom:
        return t
    if tt is Struct or tt is CStruct:
        return t.name
    if tt is Var or tt is Local:
        return None
    return t


def clause_first_key(clause: Clause) -> Any:
    head = clause.head
    if type(head) in (Struct, CStruct) and head.args:
        return index_key(head.args[0])
    return None


def head_args(clause: Clause) -> tuple:
    head = clause.head
    return head.args if type(head) in (Struct, CStruct) else ()

