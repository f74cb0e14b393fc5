"""Tabling: `:- table p/2.` answers calls to p/2 from tables, so that left-,
right- and mutually recursive predicates terminate on finite domains and
give each answer once.

The method is linear tabling with completion by strongly connected
component (the iterated fixpoint of B-Prolog and DRA):

  * A call is keyed by its variant (the same up to the names of its
    variables). A complete table answers it at once.
  * A new call's table is evaluated: its clauses are run as an ordinary
    nested query, whose answers are added to the table (each variant once).
    A recursive call met inside -- a variant whose table is being evaluated
    -- gets the answers found so far, and says that the tables above that
    one on the stack depend on it.
  * The evaluation runs again until a round adds no answer to any table.
    A table that no call of an older one depended on is the leader of its
    component: it and every table evaluated inside it are complete. Any
    other table is left incomplete: its leader's next round calls it again.

Negation: a tabled predicate is checked, before its first evaluation, to
be stratified: no cycle of calls through it passes a `\\+`, `not/1` or an
all-solutions goal (findall/3, forall/2, aggregate_all/3, bagof/3,
setof/3), whose answers would change as the tables grow. Such a cycle is a
permission error naming the predicates on it (SWI's well-founded semantics
is not implemented). A stratified program is exact: the negated call is
below the cycle, so its tables are complete before it is negated.

Invalidation: any change to any clause (assert, retract, consult) discards
every table at the next tabled call (correct, not incremental). Answers
come in the order they were found; the set is SWI's.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from . import database, datalog
from .dispatch import K_NONDET, K_USER
from .errors import InferenceLimitExceeded
from .iso_errors import domain_error, existence_error, indicator, permission_error
from .memory import check_memory
from .terms import Atom, Struct, Var, copy_term, deref, functor_key, is_ground, resolve

if TYPE_CHECKING:
    from .database import Pred
    from .machine import Machine

HIDDEN = "$tabled "          # the clauses of a tabled p/N are also the entry '$tabled p'/N
MODES = ("auto", "top_down", "bottom_up")     # `:- table p/2 as Mode`; auto: bottom up when Datalog


class Table:
    __slots__ = ("key", "call", "answers", "seen", "complete", "evaluating", "pos", "low")

    def __init__(self, key: tuple, call: Any) -> None:
        self.key = key                   # the call's variant key (Tables.by_call)
        self.call = call                 # the call's variant, its own copy
        self.answers: list[tuple[Any, bool]] = []    # instances of the call, in the order found, and
        #                                              whether each is ground (then shared, not copied)
        self.seen: set[tuple] = set()    # their variant keys
        self.complete = False
        self.evaluating = False
        self.pos = -1                    # where on the stack while evaluated
        self.low = -1                    # the oldest stack position it depends on


class Tables:
    """The tables of one engine and the stack of those being evaluated."""

    def __init__(self) -> None:
        self.tabled: dict[tuple[str, int], Pred] = {}
        self.by_call: dict[tuple, Table] = {}
        self.stack: list[Table] = []
        self.incomplete: list[Table] = []    # evaluated, left to their leader
        self.added = 0                       # answers added, ever (a round's progress)
        self.stratified: set[tuple[str, int]] = set()   # checked in this generation
        self.modes: dict[tuple[str, int], str] = {}
        self.bottom_up: dict[tuple[str, int], Any] = {}  # key -> its relations (lang.datalog), or None
        self.generation = database.CHANGES[0]
        self.work = 0                        # answer terms' sizes walked, ever
        self.started = 0                     # self.work when the outermost evaluation began

    def clear(self) -> None:
        self.by_call.clear()
        self.incomplete.clear()
        self.stratified.clear()
        self.bottom_up.clear()
        self.generation = database.CHANGES[0]


def tables(e: Machine) -> Tables:
    t = getattr(e, "tabling", None)
    if t is None:
        t = e.tabling = Tables()
    return t


def is_tabled(e: Machine, key: tuple[str, int]) -> bool:
    t = getattr(e, "tabling", None)
    return t is not None and key in t.tabled


def variant_key(t: Any) -> tuple:
    """A key equal for two terms exactly when they are variants (1 and 1.0 differ)."""
    out: list[Any] = []
    names: dict[int, int] = {}
    stack = [t]
    while stack:
        x = deref(stack.pop())
        tx = type(x)
        if tx is Var:
            out.append(("$VAR", names.setdefault(id(x), len(names))))
        elif tx is Struct:
            out.append((x.name, len(x.args)))
            stack.extend(reversed(x.args))
        elif tx is Atom:
            out.append(x)
        else:
            out.append((tx.__name__, x))
    return tuple(out)


def declare(e: Machine, key: tuple[str, int], mode: str = "auto") -> None:
    """`:- table Name/Arity` (as `mode`, one of MODES): calls to it go
    through the tables from now on."""
    reg = tables(e)
    reg.modes[key] = mode
    if key in reg.tabled:
        return
    entry = e.table.get(key)
    if entry is not None and entry[0] != K_USER:
        raise permission_error("modify", "static_procedure", indicator(*key))
    p = e.pred(key)
    reg.tabled[key] = p
    e.set_entry((HIDDEN + key[0], key[1]), K_USER, p)
    e.set_entry(key, K_NONDET, _caller(key))


def abolish_all(e: Machine) -> None:
    reg = getattr(e, "tabling", None)
    if reg is not None and not reg.stack:
        reg.clear()


def _caller(key: tuple[str, int]) -> Any:
    name, arity = key
    hidden = HIDDEN + name

    def tabled_call(e: Machine, args: tuple) -> Iterator[bool]:
        return call(e, name, hidden, args)
    tabled_call.__name__ = f"tabled {name}/{arity}"
    return tabled_call


def _follow_changes(reg: Tables) -> None:
    """Drop the tables when a clause changed since they were made (not while one is being evaluated)."""
    if not reg.stack and reg.generation != database.CHANGES[0]:
        reg.clear()


def call(e: Machine, name: str, hidden: str, args: tuple) -> Iterator[bool]:
    reg = tables(e)
    _follow_changes(reg)
    rels = _bottom_up(e, reg, (name, len(args)))
    if rels is not None:
        yield from _from_relation(e, rels[(name, len(args))], args)
        return
    goal = Struct(name, args) if args else Atom(name)
    key = variant_key(goal)
    t = reg.by_call.get(key)
    if t is None or not (t.complete or t.evaluating):
        if (name, len(args)) not in reg.stratified:
            check_stratified(e, reg, (name, len(args)))
        if t is None:
            t = reg.by_call[key] = Table(key, copy_term(resolve(goal)))
        _evaluate(e, reg, t, hidden)
    elif t.evaluating:
        top = reg.stack[-1]
        top.low = min(top.low, t.pos)
    answers = t.answers if t.complete else list(t.answers)
    for ans, ground in answers:
        mark = len(e.trail)
        if e.unify(goal, ans if ground else copy_term(ans)):
            yield True
        e.undo_to(mark)


def relation(e: Machine, key: tuple[str, int]) -> set[tuple] | None:
    """Every answer of a tabled Datalog predicate, as rows of its arguments
    (None when it is not evaluated bottom up): for a Python caller that
    wants the relation, not one solution at a time (kb.planning.reachability)."""
    reg = tables(e)
    if key not in reg.tabled:
        return None
    _follow_changes(reg)
    rels = _bottom_up(e, reg, key)
    return None if rels is None else rels[key].rows


def _bottom_up(e: Machine, reg: Tables, key: tuple[str, int]) -> Any:
    """The relations of `key`'s Datalog program, computed once per change of
    the clauses; None when it is not Datalog or is tabled top_down."""
    if key in reg.bottom_up:
        return reg.bottom_up[key]
    mode = reg.modes.get(key, "auto")
    prog = datalog.program(e, key, reg.tabled) if mode != "top_down" else None
    if prog is None:
        if mode == "bottom_up":
            raise domain_error("datalog_program", indicator(*key))
        reg.bottom_up[key] = None
        return None
    if any(not (reg.tabled[k].clauses or reg.tabled[k].dynamic) for k in prog.idb):
        reg.bottom_up[key] = None            # the top-down path raises the existence error
        return None
    rels = datalog.evaluate(prog)
    for k in prog.idb:
        if reg.modes.get(k, "auto") != "top_down":
            reg.bottom_up[k] = rels
    reg.bottom_up[key] = rels
    return rels


def _from_relation(e: Machine, rel: Any, args: tuple) -> Iterator[bool]:
    args = tuple(deref(a) for a in args)
    if all(type(a) is Var for a in args) and len({id(a) for a in args}) == len(args):
        # distinct unbound variables (the usual open call): bind, no unification
        trail = e.trail
        for row in datalog.answers(rel, args):
            mark = len(trail)
            for a, v in zip(args, row):
                a.ref = v
                trail.append(a)
            yield True
            e.undo_to(mark)
        return
    unify = e.unify
    for row in datalog.answers(rel, args):
        mark = len(e.trail)
        if all(unify(a, v) for a, v in zip(args, row)):
            yield True
        e.undo_to(mark)


def _evaluate(e: Machine, reg: Tables, t: Table, hidden: str) -> None:
    p = reg.tabled.get(functor_key(t.call))
    if p is not None and not (p.clauses or p.dynamic):
        del reg.by_call[t.key]
        raise existence_error("procedure", indicator(*functor_key(t.call)))
    if not reg.stack:
        reg.started = reg.work
    t.evaluating = True
    t.pos = t.low = len(reg.stack)
    reg.stack.append(t)
    mark = len(reg.incomplete)
    try:
        while True:
            before = reg.added
            call = copy_term(t.call)
            inner = Struct(hidden, call.args) if type(call) is Struct else Atom(hidden)
            for _ in e.solutions(inner):
                ans = resolve(call)
                k = variant_key(ans)
                # the work of a round (its answers' sizes), against the query's
                # inference limit: a table without end (p(s(X)) :- p(X)) stops
                reg.work += len(k)
                if e.inference_limit and reg.work - reg.started > e.inference_limit:
                    raise InferenceLimitExceeded(e.inference_limit)
                if k not in t.seen:
                    t.seen.add(k)
                    t.answers.append((copy_term(ans), is_ground(ans)))
                    reg.added += 1
            check_memory()
            if reg.added == before:
                break
    except BaseException:
        reg.stack.pop()
        t.evaluating = False
        for u in reg.incomplete[mark:] + [t]:     # nothing half-made is kept
            reg.by_call.pop(u.key, None)
        del reg.incomplete[mark:]
        raise
    reg.stack.pop()
    t.evaluating = False
    if t.low >= t.pos:                   # a leader: its component is complete
        for u in reg.incomplete[mark:]:
            u.complete = True
        del reg.incomplete[mark:]
        t.complete = True
    else:
        reg.incomplete.append(t)
        reg.stack[-1].low = min(reg.stack[-1].low, t.low)


NEGATING = {("\\+", 1), ("not", 1), ("findall", 3), ("findall", 4), ("forall", 2), ("aggregate_all", 3),
            ("aggregate_all", 4), ("bagof", 3), ("setof", 3)}
TRANSPARENT = {(",", 2), (";", 2), ("->", 2), ("*->", 2), ("call", 1), ("once", 1), ("ignore", 1),
               ("catch", 3), ("^", 2)}


def _calls(e: Machine, reg: Tables, key: tuple[str, int]) -> list[tuple[tuple[str, int], bool]]:
    """The user predicates a predicate's clauses call, each with whether the
    call is under a negation or an all-solutions goal."""
    p = reg.tabled.get(key) or e.preds.get(key)
    if p is None:
        return []
    out = []
    for clause in p.clauses:
        stack = [(g, False) for g in clause.body]
        while stack:
            g, neg = stack.pop()
            g = deref(g)
            if not hasattr(g, "name"):
                continue
            args = getattr(g, "args", ())
            k = (g.name, len(args))
            if k in NEGATING:
                stack.extend((a, True) for a in args)
            elif k in TRANSPARENT:
                stack.extend((a, neg) for a in args)
            elif k in e.preds or k in reg.tabled:
                out.append((k, neg))
    return out


def check_stratified(e: Machine, reg: Tables, start: tuple[str, int]) -> None:
    """Raise when a cycle of calls through `start` passes a negation."""
    edges: dict[tuple[str, int], list[tuple[tuple[str, int], bool]]] = {}
    todo = [start]
    while todo:
        k = todo.pop()
        if k in edges:
            continue
        edges[k] = _calls(e, reg, k)
        todo.extend(c for c, _ in edges[k])
    # the predicates that reach `start` back, and the negated edges among them
    back = {start}
    changed = True
    while changed:
        changed = False
        for k, cs in edges.items():
            if k not in back and any(c in back for c, _ in cs):
                back.add(k)
                changed = True
    reach = {start}
    todo = [start]
    while todo:
        for c, _ in edges.get(todo.pop(), []):
            if c not in reach:
                reach.add(c)
                todo.append(c)
    cycle = back & reach
    for k in sorted(cycle):
        for c, neg in edges[k]:
            if neg and c in cycle:
                names = ", ".join(f"{n}/{a}" for n, a in sorted(cycle))
                raise permission_error("table", "non_stratified_program",
                                       Atom(f"{k[0]}/{k[1]} negates {c[0]}/{c[1]} on the cycle {names}"))
    reg.stratified.update(k for k in cycle if k in reg.tabled)
    reg.stratified.add(start)
