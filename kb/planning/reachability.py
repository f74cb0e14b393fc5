"""The planner's relaxed reachability, stated as a Datalog program.

Grounding (kb.planning.grounding) computes, in Python, the fixpoint a
planner's translator computes with Datalog (Helmert 2009, Fast Downward's
pddl_to_prolog): from the initial facts, every operator whose positive
literals are reached adds its Add list. This module writes that fixpoint
as a Datalog program, one rule per operator and per add, and evaluates it
with the engine's tables (`:- table ... as bottom_up`, lang.datalog); the
grounder is checked against it (tests/kb/test_reachability.py: the same
facts, the same operator instances, the same compiled task on the shipped
products and on failure states) and bench/datalog.py times both. The
Python fixpoint stays the one the planner runs: the program costs more
(bench/datalog.py --cranfield prints the ratio).

The program, for operators given as frames:

  * a fluent that some operator adds or deletes is `reached_F`: its initial
    facts are `init_F` facts and `reached_F(X..) :- init_F(X..)`;
  * a fluent that nothing changes (defective/1, the breakdowns) is a table
    of facts `const_F`;
  * each static literal of an operator (part_tool/2, mate/6: proved by the
    resolution engine, never reading the state) is the table of its proofs
    over its variables, `static_OP_I(V..)`;
  * an operator is `op_OP(V..)` over the variables of its positive
    literals, with a negated goal for each condition `not(C)` that the
    constants or the statics decide; the operator's other conditions
    (negations and quantifiers over changed fluents) cannot rule an
    instance out before the search, so the fixpoint does not read them;
  * each add A is `reached_A(..) :- op_OP(V..)`, and a new object takes the
    next pool name: `reached_new(M) :- op_OP(.. V ..), pool_next(V, M)`.

A condition that could rule an instance out but is not a negated literal
(a quantifier over constants) is not stated: `NotDatalog` names it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from recall.kb.conditions import All, And, Cond, Implies, Lit, Not, Or
from recall.kb.planning.grounding import Grounder, Reach, Undeferrable, _FactIndex, _fk, _inst, _text
from recall.kb.planning.task import NEW, GroundingError, GroundTask
from recall.lang import RecallError, writeq
from recall.lang.terms import Atom, Struct, Var, deref, functor_key, resolve, variables_of

_NAME = re.compile(r"[a-z][A-Za-z0-9_]*\Z")


class NotDatalog(ValueError):
    """An operator condition the program cannot state."""


@dataclass
class OperatorRule:
    """How one operator's instances are read back from `op_OP`."""

    index: int                     # in the grounder's operators
    head: str                      # the op_ predicate
    variables: list[Var]           # the head's arguments, in order


@dataclass
class ReachabilityProgram:
    """The rules (the same for every initial state) and how a state's facts are written."""

    rules: str                     # directives, operator rules and static tables, Prolog syntax
    operators: list[OperatorRule]
    constants: Constants
    plans: list[tuple[Any, list[Any], list[Cond]]]   # Grounder._plan of each operator
    fluents: dict[tuple[str, int], tuple[str, int]]  # reached_ predicate -> fluent key
    edb: dict[tuple[str, int], str]                  # fluent key -> its init_ or const_ table

    def facts(self, init: list[Any], pool: list[Any]) -> str:
        """A state's facts: its fluents as init_ and const_ tables, the pool's order."""
        goal = self.constants.goal
        out = [goal("pool_next", pair, {}) + "." for pair in zip(pool, pool[1:])]
        if pool and (NEW, 1) in self.edb:
            out.append(goal(self.edb[(NEW, 1)], (pool[0],), {}) + ".")
        for f in init:
            pred = self.edb.get(functor_key(f))
            if pred is not None:
                out.append(goal(pred, f.args if type(f) is Struct else (), {}) + ".")
        return "\n".join(out) + "\n"

    def text(self, init: list[Any], pool: list[Any]) -> str:
        """The whole program for one state (to read, or to give another Datalog system)."""
        return self.rules + self.facts(init, pool)


def _pred(prefix: str, name: str) -> str:
    text = f"{prefix}_{'new' if name == NEW else name}"
    if not _NAME.match(text):
        raise NotDatalog(f"{name}: a predicate name Datalog cannot carry")
    return text


class Constants:
    """Ground values Datalog cannot carry (a pose, a float) as opaque atoms,
    `c_N`, and back: to a Datalog program a constant is a name."""

    def __init__(self) -> None:
        self.atoms: dict[Any, Atom] = {}
        self.values: dict[str, Any] = {}

    def arg(self, x: Any, names: dict[int, str]) -> str:
        x = deref(x)
        if type(x) is Var:
            return names.setdefault(id(x), f"V{len(names)}")
        if type(x) is Atom or type(x) is int:
            return writeq(x)
        if variables_of(x):
            raise NotDatalog(f"{writeq(x)}: a compound term with variables (Datalog arguments are constants)")
        a = self.atoms.get(x)
        if a is None:
            a = self.atoms[x] = Atom(f"c_{len(self.atoms)}")
            self.values[a.name] = x
        return a.name

    def value(self, x: Any) -> Any:
        x = deref(x)
        return self.values.get(x.name, x) if type(x) is Atom else x

    def goal(self, pred: str, args: Any, names: dict[int, str]) -> str:
        return f"{pred}({', '.join(self.arg(a, names) for a in args)})" if args else pred


class _Writer:
    def __init__(self, grounder: Grounder) -> None:
        self.g = grounder
        self.constants = Constants()
        self.clauses: dict[str, list[str]] = {}       # predicate -> its clauses (kept together)
        self.tabled: set[tuple[str, int]] = set()
        self.edb: set[tuple[str, int]] = set()
        self.fluents: dict[tuple[str, int], tuple[str, int]] = {}
        self.const_keys: dict[tuple[str, int], str] = {}   # constant fluent -> its const_ table

    def reached(self, key: tuple[str, int]) -> str:
        name = _pred("reached", key[0])
        known = self.fluents.get((name, key[1]))
        if known is not None and known != key:       # '$new'/1 and a fluent new/1
            raise NotDatalog(f"{name}/{key[1]}: two fluents would share it")
        if known is None:
            self.fluents[(name, key[1])] = key
            self.tabled.add((name, key[1]))
            init = _pred("init", key[0])
            self.edb.add((init, key[1]))
            vs = ", ".join(f"X{i}" for i in range(key[1]))
            self.add(name, f"{name}({vs}) :- {init}({vs})." if key[1] else f"{name} :- {init}.")
        return name

    def edb_facts(self, pred: str, arity: int, rows: list[tuple]) -> None:
        self.edb.add((pred, arity))
        for row in rows:
            self.add(pred, self.constants.goal(pred, row, {}) + ".")

    def add(self, pred: str, clause: str) -> None:
        self.clauses.setdefault(pred, []).append(clause)

    def literal(self, op: int, i: int, c: Any, names: dict[int, str]) -> str:
        g = self.g
        t = deref(c)
        if g.is_fluent(t):
            if g.is_changed(t):
                return self.constants.goal(self.reached(functor_key(t)), t.args if type(t) is Struct else (), names)
            const = self.const_keys[functor_key(t)] = _pred("const", functor_key(t)[0])
            self.edb.add((const, functor_key(t)[1]))
            return self.constants.goal(const, t.args if type(t) is Struct else (), names)
        own = variables_of(t)
        pred = f"static_{op}_{i}"
        try:
            sols = g.static_solutions(t, {})
        except (GroundingError, RecallError) as exc:   # provable only with its arguments bound
            raise NotDatalog(f"operator {g.operators[op].name}: {writeq(t)} cannot be enumerated: {exc}") from None
        rows = [tuple(deref(b[id(v)]) for v in own) for b in sols]
        self.edb_facts(pred, len(own), sorted(set(rows), key=repr))
        return self.constants.goal(pred, own, names)

    def condition(self, op: int, i: int, c: Cond, names: dict[int, str]) -> str | None:
        """The negated goal a condition is, or None when it cannot rule an instance out."""
        if not _can_fail(self.g, c):
            return None
        if type(c) is Not and type(c.body) is Lit:
            return "\\+ " + self.literal(op, i, c.body.term, names)
        raise NotDatalog(f"operator {self.g.operators[op].name}: the condition {writeq(c.term)} "
                         "rules instances out but is not a negated literal")


def _can_fail(g: Grounder, c: Cond) -> bool:
    """Can the grounder's three-valued check (Grounder._tri) give False?"""
    t = type(c)
    if t is Lit:
        term = c.term
        return not (g.is_fluent(term) and (g.is_changed(term) or functor_key(term) in g.deferred))
    if t is Not:
        return _can_hold(g, c.body)
    if t is And:
        return any(_can_fail(g, x) for x in c.items)
    if t is All:
        return _can_fail(g, c.body)
    if t is Implies:
        return _can_hold(g, c.ante) and _can_fail(g, c.cons)
    if t is Or:
        return _can_fail(g, c.left) and _can_fail(g, c.right)
    return True


def _can_hold(g: Grounder, c: Cond) -> bool:
    """Can it give True? (Over-estimated where it is not plain.)"""
    t = type(c)
    if t is Lit:
        return _can_fail(g, c)
    if t is Not:
        return _can_fail(g, c.body)
    if t is And:
        return all(_can_hold(g, x) for x in c.items)
    if t is Implies:
        return _can_fail(g, c.ante) or _can_hold(g, c.cons)
    return True


def program(grounder: Grounder) -> ReachabilityProgram:
    """The reachability program of the grounder's operators (with its deferred constants)."""
    g = grounder
    w = _Writer(g)
    rules: list[OperatorRule] = []
    w.edb.add(("pool_next", 2))
    plans = [g._plan(op) for op in g.operators]
    for k, (op, lits, complex_) in enumerate(plans):
        g._frame = op.name
        names: dict[int, str] = {}
        for c in lits:
            if functor_key(c) in g.deferred:
                raise Undeferrable(f"{writeq(resolve(c))} is a condition that binds: it must be decided")
        body = [w.literal(k, i, c, names) for i, c in enumerate(lits)]
        variables: list[Var] = []
        for c in lits:
            for v in variables_of(deref(c)):
                if all(v is not u for u in variables):
                    variables.append(v)
        known = {id(v) for v in variables}
        loose = [v for v in variables_of(op.template) if id(v) not in known]
        if loose:
            raise NotDatalog(f"operator {op.name}: {writeq(loose[0])} is bound by no positive literal")
        body += [n for j, c in enumerate(complex_) if (n := w.condition(k, len(lits) + j, c, names)) is not None]
        head = _pred("op", op.name)
        w.tabled.add((head, len(variables)))
        head_goal = w.constants.goal(head, variables, names)
        w.add(head, f"{head_goal} :- {', '.join(body)}." if body else f"{head_goal}.")
        for a in op.add:
            a = deref(a)
            if any(id(v) not in known for v in variables_of(a)):
                raise NotDatalog(f"operator {op.name}: its add {writeq(a)} has a variable no literal binds")
            fluent = w.reached(functor_key(a))
            w.add(fluent, f"{w.constants.goal(fluent, a.args if type(a) is Struct else (), names)} :- {head_goal}.")
        for v in op.fresh_vars:
            fluent = w.reached((NEW, 1))
            w.add(fluent, f"{fluent}(M) :- {head_goal}, pool_next({w.constants.arg(v, names)}, M).")
        rules.append(OperatorRule(k, head, variables))
    edb = {key: _pred("init", key[0]) for key in w.fluents.values()}
    edb.update(w.const_keys)
    header = [f":- table {name}/{n} as bottom_up." for name, n in sorted(w.tabled)]
    header += [f":- dynamic {name}/{n}." for name, n in sorted(w.edb)]
    lines = [c for cs in w.clauses.values() for c in cs]
    return ReachabilityProgram("\n".join(header + lines) + "\n", rules, w.constants, plans, w.fluents, edb)


class Reachability:
    """The program consulted once into an engine of its own; each state's
    facts replace the last state's (a reconsult of one source), and the
    tables, which follow every change of the clauses, are evaluated again."""

    def __init__(self, grounder: Grounder) -> None:
        from recall.lang import Engine
        self.program = program(grounder)
        self.engine = Engine(load_library=False)      # the program calls nothing of the library
        self.engine.consult_text(self.program.rules, "reachability.pl")

    def evaluate(self, init: list[Any], pool: list[Any]) -> tuple[list[Any], dict[int, list[tuple]]]:
        """The facts reached from `init` (fluent terms) and each operator's rows."""
        from recall.lang.tabling import relation
        prog, e = self.program, self.engine
        e.consult_text(prog.facts(init, pool), "state.pl")
        value = prog.constants.value

        def rows(key: tuple[str, int]) -> set[tuple]:
            got = relation(e, key)
            if got is None:
                raise NotDatalog(f"{key[0]}/{key[1]}: the engine did not evaluate it bottom up")
            return got

        facts: list[Any] = []
        for pred, (fluent, n) in prog.fluents.items():
            for row in rows(pred):
                facts.append(Struct(fluent, tuple(value(a) for a in row)) if n else Atom(fluent))
        return facts, {r.index: [tuple(value(a) for a in row) for row in rows((r.head, len(r.variables)))]
                       for r in prog.operators}

    def reach(self, grounder: Grounder, init: list[Any], pool_size: int) -> Reach:
        """The grounder's Reach (the same operators), computed by the program."""
        g = grounder
        init, pool = g.prepare(init, pool_size)
        derived, rows = self.evaluate(init, pool)
        instances: dict[Any, tuple[int, dict[int, Any]]] = {}
        order: list[Any] = []
        for r in self.program.operators:
            op = g.operators[r.index]
            # an instance proved by several bindings (a static with alternative
            # proofs) takes the least one, so that the task does not depend on
            # the order of a set
            least: dict[Any, tuple[tuple, Any, dict[int, Any]]] = {}
            for row in rows[r.index]:
                b = {id(v): x for v, x in zip(r.variables, row)}
                inst = _inst(op.template, b)
                key = _fk(inst)
                seen = least.get(key)
                if seen is None or _text(Struct("b", row)) < _text(Struct("b", seen[0])):
                    least[key] = (row, inst, b)
            for key, (_, inst, b) in least.items():
                instances[key] = (r.index, b)
                order.append(inst)
        reached = _FactIndex(init)          # the initial facts are reached, those of the program's tables too
        for f in derived:
            if not reached.contains(f):
                reached.add(f)
        if pool and not reached.contains(Struct(NEW, (pool[0],))):
            reached.add(Struct(NEW, (pool[0],)))
        return Reach(init, pool, self.program.plans, reached, instances, order)

    def ground(self, grounder: Grounder, init: list[Any], pool_size: int) -> GroundTask:
        """The ground task compiled from the program's fixpoint."""
        r = self.reach(grounder, init, pool_size)
        return grounder._compile(r.plans, r.instances, r.order, r.reached, r.init, r.pool)


def reach(grounder: Grounder, init: list[Any], pool_size: int) -> Reach:
    return Reachability(grounder).reach(grounder, init, pool_size)


def ground(grounder: Grounder, init: list[Any], pool_size: int) -> GroundTask:
    return Reachability(grounder).ground(grounder, init, pool_size)
