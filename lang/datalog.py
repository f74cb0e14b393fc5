"""Bottom-up evaluation of tabled predicates whose rules are Datalog.

A tabled predicate is evaluated bottom up when it and every predicate its
rules reach are Datalog (checked once per change of the clauses):

  * every predicate reached is tabled and defined by rules, or is a table of
    ground facts (the extensional database);
  * heads and body goals have atoms, integers and variables as arguments
    (no compound term, no float: 1 and 1.0 must not meet in a Python set);
  * bodies are conjunctions of such goals (no builtin, no cut), and every
    variable of a head occurs in its body (range restricted);
  * a goal may be negated (`\\+ G`) when G's predicate is a table of facts
    and every variable of G occurs in a positive goal of the body (safe):
    negation of the extensional database is stratified by construction,
    and is read as a filter once the positive goals have bound G.

Then all of them are computed together by the semi-naive fixpoint: each
round joins the answers new in the last round (read first) with the
rest, through hash indexes on the argument positions a goal has bound
when it is reached, and keeps what is new. The answers are those the
top-down tables give (tests/lang/test_tabling.py checks both ways); a call
is answered from the whole relation, through an index on its bound
arguments. Anything else is left to the top-down tables (lang.tabling).
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import TYPE_CHECKING, Any

from .compile import CStruct, Local
from .memory import check_memory
from .terms import Atom, Struct, deref

if TYPE_CHECKING:
    from .machine import Machine

Key = tuple[str, int]
Row = tuple[Any, ...]


class Rule:
    __slots__ = ("head", "head_args", "body", "negated", "nvars")

    def __init__(self, head: Key, head_args: tuple, body: list[tuple[Key, tuple]], nvars: int,
                 negated: frozenset[int] = frozenset()) -> None:
        self.head = head
        self.head_args = head_args       # Local (a variable) or a constant, per position
        self.body = body                 # (predicate, args) per goal, in order
        self.negated = negated           # the positions in body of the negated goals
        self.nvars = nvars


class Program:
    """The rules of the tabled predicates reached, and the facts they read."""

    def __init__(self) -> None:
        self.rules: list[Rule] = []
        self.idb: set[Key] = set()
        self.edb: dict[Key, set[Row]] = {}


def _atomic(x: Any) -> bool:
    return type(x) is Atom or type(x) is int


def _args(t: Any) -> tuple | None:
    """The arguments of a compiled head or goal, or None if it is not Datalog."""
    t = deref(t)
    if type(t) is Atom:
        return ()
    if not isinstance(t, (Struct, CStruct)):      # Struct, a body's Goal, or CStruct
        return None
    for a in t.args:
        if type(a) is not Local and not _atomic(a):
            return None
    return t.args


def program(e: Machine, start: Key, tabled: dict[Key, Any]) -> Program | None:
    """The Datalog program of `start` and what it reaches, or None."""
    prog = Program()
    todo = [start]
    while todo:
        key = todo.pop()
        if key in prog.idb or key in prog.edb:
            continue
        p = tabled.get(key) if key in tabled else e.preds.get(key)
        if p is None:
            return None
        if key not in tabled:
            if not _edb(prog, key, p.clauses):
                return None
            continue
        prog.idb.add(key)
        for clause in p.clauses:
            rule = _rule(key, clause)
            if rule is None:
                return None
            prog.rules.append(rule)
            todo.extend(k for k, _ in rule.body)
    if any(r.body[i][0] in prog.idb for r in prog.rules for i in r.negated):
        return None              # negation of a rule-defined table: left to the top-down check
    return prog


def _edb(prog: Program, key: Key, clauses: Iterable[Any]) -> bool:
    """Keep `key`'s clauses as facts of the program; False if one is not a ground fact."""
    rows: set[Row] = set()
    for c in clauses:
        if c.body or c.nvars:
            return False
        args = _args(c.head)
        if args is None or any(type(a) is Local for a in args):
            return False
        rows.add(tuple(args))
    prog.edb[key] = rows
    return True


def _rule(key: Key, clause: Any) -> Rule | None:
    head_args = _args(clause.head)
    if head_args is None:
        return None
    body = []
    negated: set[int] = set()
    bound: set[int] = set()
    for g in clause.body:
        g = deref(g)
        neg = isinstance(g, (Struct, CStruct)) and g.name == "\\+" and len(g.args) == 1
        if neg:
            g = deref(g.args[0])
        args = _args(g)
        if args is None:        # control constructs and builtins: not user predicates, refused by program()
            return None
        if neg:
            negated.add(len(body))
        else:
            bound.update(a.i for a in args if type(a) is Local)
        body.append(((g.name, len(args)), tuple(args)))
    if any(type(a) is Local and a.i not in bound for a in head_args):
        return None          # not range restricted
    if any(type(a) is Local and a.i not in bound for i in negated for a in body[i][1]):
        return None          # a negated goal with a variable no positive goal binds: not safe
    return Rule(key, tuple(head_args), body, clause.nvars, frozenset(negated))


class Relation:
    """A set of rows with hash indexes on the argument positions asked for."""

    __slots__ = ("rows", "indexes")

    def __init__(self, rows: Iterable[Row] = ()) -> None:
        self.rows: set[Row] = set(rows)
        self.indexes: dict[tuple[int, ...], dict[Row, list[Row]]] = {}

    def index(self, positions: tuple[int, ...]) -> dict[Row, list[Row]]:
        ix = self.indexes.get(positions)
        if ix is None:
            ix = self.indexes[positions] = {}
            for r in self.rows:
                ix.setdefault(tuple(r[i] for i in positions), []).append(r)
        return ix

    def add(self, new: Iterable[Row]) -> None:
        for r in new:
            self.rows.add(r)
            for positions, ix in self.indexes.items():
                ix.setdefault(tuple(r[i] for i in positions), []).append(r)


def evaluate(prog: Program) -> dict[Key, Relation]:
    """The least fixpoint of the program's rules, semi-naive."""
    full: dict[Key, Relation] = {k: Relation(rows) for k, rows in prog.edb.items()}
    for k in prog.idb:
        full[k] = Relation()
    # per rule and per goal of a tabled predicate: the body with that goal
    # first (it reads the last round's new answers, the fewest), the rest in order
    orders = []
    for r in prog.rules:
        # the negated goals last: they filter what the positive ones bound
        first = [i for i in range(len(r.body)) if i not in r.negated] + sorted(r.negated)
        deltas = [(j, [j] + [i for i in first if i != j]) for j, (k, _) in enumerate(r.body)
                  if k in prog.idb and j not in r.negated]
        orders.append((r, (first, _plan(r, first)), [(j, o, _plan(r, o)) for j, o in deltas]))
    # the first round: every rule on the facts (the IDB relations are empty)
    delta: dict[Key, Relation] = {k: Relation() for k in prog.idb}
    fresh: dict[Key, set[Row]] = {k: set() for k in prog.idb}
    for rule, (order, plan), _ in orders:
        _fire(rule, plan, [full[rule.body[i][0]] for i in order], fresh[rule.head], full[rule.head].rows)
    while True:
        for k in prog.idb:
            new = fresh[k] - full[k].rows
            full[k].add(new)
            delta[k] = Relation(new)
            fresh[k] = set()
        if not any(d.rows for d in delta.values()):
            return full
        check_memory()
        for rule, _, deltas in orders:
            for j, order, plan in deltas:
                k = rule.body[j][0]
                if delta[k].rows:
                    sources = [delta[k] if i == j else full[rule.body[i][0]] for i in order]
                    _fire(rule, plan, sources, fresh[rule.head], full[rule.head].rows)


def _plan(rule: Rule, order: list[int]) -> list[tuple[tuple[int, ...], tuple[Any, ...], list[tuple[int, int]],
                                                    list[tuple[int, int]], bool]]:
    """Per body goal, in `order`: the positions bound when it is reached,
    what binds them (a slot or a constant), the slots it binds (position,
    slot), the positions that must equal a slot it binds itself, and
    whether it is negated (then every position is bound)."""
    bound: set[int] = set()
    out = []
    for i in order:
        args = rule.body[i][1]
        positions, keys, binds, checks = [], [], [], []
        mine: dict[int, int] = {}
        for pos, a in enumerate(args):
            if type(a) is Local:
                if a.i in bound:
                    positions.append(pos)
                    keys.append(a)
                elif a.i in mine:
                    checks.append((pos, mine[a.i]))
                else:
                    mine[a.i] = pos
                    binds.append((pos, a.i))
            else:
                positions.append(pos)
                keys.append(a)
        bound.update(mine)
        out.append((tuple(positions), tuple(keys), binds, checks, i in rule.negated))
    return out


def _fire(rule: Rule, plan: list, sources: list[Relation], out: set[Row], known: set[Row]) -> None:
    """Add to `out` every head row the body joins give (not in `known`)."""
    env: list[Any] = [None] * rule.nvars
    head = rule.head_args
    last = len(plan)

    def walk(j: int) -> None:
        if j == last:
            row = tuple(env[a.i] if type(a) is Local else a for a in head)
            if row not in known:
                out.add(row)
            return
        positions, keys, binds, checks, negated = plan[j]
        src = sources[j]
        if negated:
            if tuple(env[k.i] if type(k) is Local else k for k in keys) not in src.index(positions):
                walk(j + 1)
            return
        if positions:
            key = tuple(env[k.i] if type(k) is Local else k for k in keys)
            rows: Iterable[Row] = src.index(positions).get(key, ())
        else:
            rows = src.rows
        for r in rows:
            if checks and any(r[p] != r[q] for p, q in checks):
                continue
            for p, i in binds:
                env[i] = r[p]
            walk(j + 1)
    walk(0)


def answers(rel: Relation, call_args: tuple) -> Iterator[Row]:
    """The rows of `rel` that may match a call (its atomic arguments bound)."""
    positions = tuple(i for i, a in enumerate(call_args) if _atomic(deref(a)))
    if not positions:
        return iter(rel.rows)
    key = tuple(deref(call_args[i]) for i in positions)
    return iter(rel.index(positions).get(key, ()))
