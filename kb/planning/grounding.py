"""Ground operators, computed by the engine once per problem, and compact states.

The operator frames stay the single source of truth; this module derives
from them, for one initial state, the ground task the searches run on.

Grounding (as a planner's translator does with Datalog). A relaxed
reachability fixpoint, semi-naive: starting from the initial facts, every
operator's positive literals are joined -- fluents against the facts
reached so far (at least one of them new in this round), static literals
proved by the resolution engine with the bindings so far (memoized: they are
static) -- and each instance adds its Add list to the reached facts. Facts
of predicates that no operator adds or deletes (defective/1, the breakdowns)
are constants: a condition on them is decided here, so an operation on a
broken tool is never grounded at all. A constant the kb defers
(grounding_deferred/1: defective/1) is the exception: its conditions become
facts of the task, so that one grounding serves every set of defects, and
kb.planning.task_cache.specialize decides them for each failure. When no new
fact appears, the remaining conditions of every instance (negations, all/3,
implications, disjunctions) are compiled against the reached facts, the
only ones a reachable state can hold:

  * all(X, List, C) over a ground list becomes the conjunction of its members;
  * a negation not(C) whose C has free variables is grounded over the facts
    that can match them: (assembled(C), represented_by(C, X)) -> not(defective(X))
    becomes one "nogood" per object X that can represent C;
  * what is left is a positive mask, a negative mask, nogood masks (sets of
    facts that must not hold together) and, rarely, a general formula.

A static literal whose proof reads the state cannot be grounded: that is an
error naming the frame and the condition (`GroundingError`).

Objects created by an operation (a template variable no condition binds,
feed_part's Obj) come from a bounded pool, named as the lifted planner names
them (obj_N after the highest obj_N of the initial state), used in order: a
hidden fact '$new'(obj_N) says which name is next, so a feed is one ground
operation per feeder and pool name, and states that differ only in which new
name a part got are the same state. The pool holds `new_objects_bound/2` names
(planning.kb: one per goal component whose part type a feeder supplies --
each object ends up representing at most one component, so a plan needing
more feeds than that wastes them); past it, no feed is offered.

The result is a kb.planning.task.GroundTask: compact states, indexed successors.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from recall.kb.conditions import All, And, Cond, Implies, Lit, Not, parse
from recall.kb.operators import Operator, frame_location, order_conditions
from recall.kb.planning.task import FRESH_PREFIX, NEW, GroundingError, GroundOp, GroundTask, _and, _not, _or, next_fresh
from recall.lang import writeq
from recall.lang.terms import Atom, Struct, Var, deref, functor_key, resolve, substitute, to_list, variables_of


class Undeferrable(Exception):
    """A deferred constant whose conditions cannot be left to the state."""


class StateRead(Exception):
    """A proof meant to read no planning state asked for a fluent."""


class NoState:
    """The overlay of a proof that must not read the planning state (static
    literals, state-independent features): reading a fluent raises StateRead."""

    def match(self, goal: Any) -> Iterable[Any]:
        raise StateRead(goal)


# ---------------------------------------------------------------------------
# grounding

def changed_fluents(operators: list[Operator]) -> set[tuple[str, int]]:
    """The fluents some operation adds or deletes; the others are constants
    of a state (defective/1, the breakdowns), decided when grounding."""
    changed = {(NEW, 1)}
    for op in operators:
        for c in op.add + op.delete:
            changed.add(functor_key(c))
    return changed


def deferred_constants(engine: Any) -> frozenset[tuple[str, int]]:
    """The constants planning.kb's grounding_deferred(Name/Arity) leaves to
    the state: facts that vary from one failure to the next (defective/1),
    so that one grounding serves them all (kb.planning.task_cache.specialize)."""
    out = set()
    sig = Var()
    for _ in engine.run(Struct("grounding_deferred", (sig,))):
        s = resolve(sig)
        if type(s) is Struct and s.name == "/" and len(s.args) == 2 and type(s.args[0]) is Atom \
                and type(s.args[1]) is int:
            out.add((s.args[0].name, s.args[1]))
    return frozenset(out)


def fact_key(t: Any) -> tuple[str, int]:
    """A fact's (name, arity)."""
    return functor_key(t)


def constants_of(facts: Iterable[Any], changed: set[tuple[str, int]]) -> list[Any]:
    """The facts of a state that no operation changes (see changed_fluents)."""
    return [f for f in facts if functor_key(f) not in changed]


@dataclass
class Reach:
    """What the reachability fixpoint found, before the task is compiled from it."""

    init: list[Any]                                  # the initial facts (deferred constants left out)
    pool: list[Any]                                  # the names of new objects, in order
    plans: list[tuple[Operator, list[Any], list[Cond]]]   # per operator: its literals, its other conditions
    reached: _FactIndex
    instances: dict[Any, tuple[int, dict[int, Any]]]  # instance key -> (operator index, binding)
    order: list[Any]                                 # the instances, in the order met


class Grounder:
    def __init__(self, engine: Any, operators: list[Operator], fluents: dict[tuple[str, int], tuple[str, ...]],
                 interchangeable: dict[tuple[str, int], tuple[int, ...]],
                 deferred: frozenset[tuple[str, int]] = frozenset()) -> None:
        self.engine = engine
        # constants left to the state (kb.planning.task_cache.specialize decides them):
        # their conditions are compiled to facts of the task, the potential ones
        self.deferred = deferred
        self._potential: list[Any] = []
        self.operators = operators
        self.fluents = fluents
        self.interchangeable = interchangeable
        self.changed = changed_fluents(operators)
        self._static: dict[Any, list[tuple]] = {}
        self._term_vars: dict[int, tuple[Any, list[Any]]] = {}
        self._static_by_values: dict[tuple, tuple[list[Any], list[tuple]]] = {}
        self._flat: dict[int, tuple[Any, bool]] = {}     # literal -> (itself, all arguments atomic)
        self._vars: dict[int, tuple[Any, list[int]]] = {}
        self._formulas: dict[tuple, Any] = {}
        self._frame = ""
        self._cond: Any = None
        self._is_fluent: dict[int, tuple[Any, bool, bool]] = {}   # id(literal) -> (it, fluent, changed)

    # -- literals -----------------------------------------------------------------
    def is_fluent(self, t: Any) -> bool:
        hit = self._is_fluent.get(id(t))
        if hit is None:
            k = functor_key(t)
            hit = self._is_fluent[id(t)] = (t, k in self.fluents or k == (NEW, 1), k in self.changed)
        return hit[1]

    def is_changed(self, t: Any) -> bool:
        """A fluent literal some operation adds or deletes (the literal's key, memoized)."""
        hit = self._is_fluent.get(id(t))
        if hit is None:
            self.is_fluent(t)
            hit = self._is_fluent[id(t)]
        return hit[2]

    def static_solutions(self, term: Any, b: dict[int, Any]) -> list[dict[int, Any]]:
        """Bindings of the term's free variables that the engine proves
        (memoized by the shape of the instance, and first by the values the
        binding gives the term's own variables: the joins ask the same again)."""
        own = self._term_vars.get(id(term))
        if own is None:
            own = self._term_vars[id(term)] = (term, variables_of(term))
        key = (id(term), tuple(b.get(id(v)) for v in own[1]))
        known = self._static_by_values.get(key)
        if known is None:
            inst = substitute(term, b)
            known = self._static_by_values[key] = (variables_of(inst), self._proved(inst))
        free, hit = known
        out = []
        for values in hit:
            nb = dict(b)
            for v, x in zip(free, values):
                nb[id(v)] = x
            out.append(nb)
        return out

    def _proved(self, inst: Any) -> list[tuple]:
        """The values of the instance's free variables in each proof, memoized by its shape."""
        free = variables_of(inst)
        key = _shape(inst)
        hit = self._static.get(key)
        if hit is None:
            e = self.engine
            sols: list[tuple] = []
            try:
                with e.overlay(NoState()):
                    for _ in e.run(inst):
                        sols.append(tuple(resolve(v) for v in free))
            except StateRead as exc:
                raise GroundingError(
                    f"{frame_location(e, self._frame, 'op_functionality')}: operator {self._frame}: the "
                    f"condition {writeq(resolve(self._cond))} cannot be grounded: proving it reads the "
                    f"planning state ({writeq(resolve(exc.args[0]))}); write the fluent in the operator's "
                    f"conditions instead") from None
            hit = self._static[key] = sols
            for s in hit:
                if any(variables_of(x) for x in s):
                    raise GroundingError(
                        f"{frame_location(e, self._frame, 'op_functionality')}: operator {self._frame}: the "
                        f"condition {writeq(resolve(self._cond))} leaves a variable unbound")
        return hit

    def matches(self, term: Any, b: dict[int, Any], facts: _FactIndex) -> Iterator[tuple[dict[int, Any], Any]]:
        """(binding, fact) for each fact of `facts` the fluent literal matches."""
        t = deref(term)
        first = _walk(t.args[0], b) if type(t) is Struct and t.args else None
        flat = self._flat.get(id(t))
        if flat is None:
            flat = self._flat[id(t)] = (t, all(type(deref(a)) is not Struct for a in t.args)
                                        if type(t) is Struct else False)
        if flat[1]:
            pargs = [deref(a) for a in t.args]
            for f in facts.candidates(functor_key(t), first):
                out = b
                for p, g in zip(pargs, f.args):
                    if type(p) is Var:
                        bound = out.get(id(p))
                        if bound is None:
                            if out is b:
                                out = dict(b)
                            out[id(p)] = g
                        elif bound is not g and bound != g:
                            break
                    elif p is not g and p != g:
                        break
                else:
                    yield out, f
            return
        for f in facts.candidates(functor_key(t), first):
            nb = match_ground(t, f, b)
            if nb is not None:
                yield nb, f

    # -- the fixpoint -----------------------------------------------------------------
    def ground(self, init: Iterable[Any], pool_size: int) -> GroundTask:
        r = self.reach(init, pool_size)
        return self._compile(r.plans, r.instances, r.order, r.reached, r.init, r.pool)

    def prepare(self, init: Iterable[Any], pool_size: int) -> tuple[list[Any], list[Any]]:
        """The initial facts (the deferred constants left out) and the names
        of new objects; the constants of this grounding are set from them."""
        init = [resolve(f) for f in init]
        if self.deferred:
            init = [f for f in init if functor_key(f) not in self.deferred]
        self._potential = []
        start = next_fresh(init)
        pool = [Atom(f"{FRESH_PREFIX}{start + i}") for i in range(pool_size)]
        self.constants = _FactIndex(f for f in init if functor_key(f) not in self.changed)
        return init, pool

    def reach(self, init: Iterable[Any], pool_size: int) -> Reach:
        """The relaxed reachability fixpoint: the facts reached and the
        operator instances met (kb.planning.reachability states it as Datalog)."""
        init, pool = self.prepare(init, pool_size)
        reached = _FactIndex(init)
        if pool:
            reached.add(Struct(NEW, (pool[0],)))
        plans = [self._plan(op) for op in self.operators]
        for _, lits, _ in plans:
            for c in lits:
                if functor_key(c) in self.deferred:
                    raise Undeferrable(f"{writeq(resolve(c))} is a condition that binds: it must be decided")
        instances: dict[Any, tuple[int, dict[int, Any]]] = {}
        order: list[Any] = []
        delta = _FactIndex(reached.all())
        first_round = True
        while True:
            new_facts: list[Any] = []
            for k, (op, lits, complex_) in enumerate(plans):
                self._frame = op.name
                fluent_pos = [i for i, c in enumerate(lits) if self.is_fluent(c)]
                if not fluent_pos:
                    if not first_round:
                        continue
                    sources = [None]
                else:
                    sources = [i for i in fluent_pos if delta.has(functor_key(lits[i]))]
                for src in sources:
                    for b in self._join(lits, 0, {}, reached, delta, src):
                        inst = _inst(op.template, b)
                        ikey = _fk(inst)
                        if ikey in instances:
                            continue
                        if any(self._tri(c, b) is False for c in complex_):
                            continue
                        instances[ikey] = (k, b)
                        order.append(inst)
                        for a in op.add:
                            fact = _inst(a, b)
                            if not reached.contains(fact):
                                new_facts.append(fact)
                        for v in op.fresh_vars:
                            nxt = self._next_pool(b[id(v)], pool)
                            if nxt is not None:
                                f = Struct(NEW, (nxt,))
                                if not reached.contains(f):
                                    new_facts.append(f)
            first_round = False
            delta = _FactIndex([])
            for f in new_facts:
                if not reached.contains(f):
                    reached.add(f)
                    delta.add(f)
            if not delta.size:
                break
        return Reach(init, pool, plans, reached, instances, order)

    def _plan(self, op: Operator) -> tuple[Operator, list[Any], list[Cond]]:
        term = resolve(_functionality(op))
        ordered = order_conditions(op, term)
        lits, complex_ = [], []
        for c in ordered:
            node = parse(c)
            (lits if type(node) is Lit else complex_).append(c if type(node) is Lit else node)
        # a new-object variable takes the pool name that is next ('$new'(Name))
        lits = [Struct(NEW, (v,)) for v in op.fresh_vars] + lits
        return op, lits, complex_

    def _next_pool(self, name: Any, pool: list[Any]) -> Any:
        try:
            i = pool.index(name)
        except ValueError:
            return None
        return pool[i + 1] if i + 1 < len(pool) else None

    def _join(self, lits: list[Any], i: int, b: dict[int, Any], reached: _FactIndex, delta: _FactIndex,
              src: int | None) -> list[dict[int, Any]]:
        """The bindings that satisfy lits[i:] from b, in depth-first order
        (computed a literal at a time: no generator per level)."""
        out = [b]
        for j in range(i, len(lits)):
            c = lits[j]
            self._cond = c
            nxt: list[dict[int, Any]] = []
            if self.is_fluent(c):
                facts = (delta if j == src else reached) if self.is_changed(c) else self.constants
                for cb in out:
                    for nb, _ in self.matches(c, cb, facts):
                        nxt.append(nb)
            else:
                for cb in out:
                    nxt.extend(self.static_solutions(c, cb))
            if not nxt:
                return nxt
            out = nxt
        return out

    # -- three-valued check during the fixpoint: False only when constants decide it
    def _tri(self, c: Cond, b: dict[int, Any]) -> bool | None:
        t = type(c)
        if t is Lit:
            term = c.term
            if self.is_fluent(term):
                if self.is_changed(term) or functor_key(term) in self.deferred:
                    return None
                found = any(True for _ in self.matches(term, b, self.constants))
                return found
            self._cond = term
            return bool(self.static_solutions(term, b))
        if t is Not:
            v = self._tri(c.body, b)
            return None if v is None else not v
        if t is And:
            out: bool | None = True
            for x in c.items:
                if type(x) is Lit and not self.is_fluent(x.term):
                    sols = self.static_solutions(x.term, b)
                    if not sols:
                        return False
                    if len(sols) == 1:
                        b = sols[0]
                        continue
                    return None
                v = self._tri(x, b)
                if v is False:
                    return False
                if v is None:
                    out = None
            return out
        if t is All:
            items = to_list(resolve(substitute(c.items, b)))
            if items is None:
                return None
            out = True
            for x in items:
                nb = dict(b)
                nb[id(deref(c.var))] = x
                v = self._tri(c.body, nb)
                if v is False:
                    return False
                if v is None:
                    out = None
            return out
        if t is Implies:
            ante = self._tri(c.ante, b)
            if ante is False:
                return True
            cons = self._tri(c.cons, b)
            if cons is True:
                return True
            if ante is True and cons is False:
                return False
            return None
        left, right = self._tri(c.left, b), self._tri(c.right, b)
        if left is True or right is True:
            return True
        if left is False and right is False:
            return False
        return None

    # -- compiling the ground task ----------------------------------------------------------
    def _compile(self, plans: list, instances: dict, order: list, reached: _FactIndex,
                 init: list[Any], pool: list[Any]) -> GroundTask:
        facts = sorted(reached.all(), key=_text)
        index = {_fk(f): i for i, f in enumerate(facts)}
        self._index = index
        # read in the facts' order, not the order the fixpoint met them: the
        # task is then the same whichever fixpoint reached them (kb.planning.reachability)
        self._reached = _FactIndex(facts)
        hidden = 0
        for f in facts:
            if f.name == NEW:
                hidden |= 1 << index[_fk(f)]
        ops: list[GroundOp] = []
        for inst in sorted(order, key=_text):
            k, b = instances[_fk(inst)]
            op, lits, complex_ = plans[k]
            self._frame = op.name
            pre = 0
            for c in lits:
                if self.is_fluent(c) and self.is_changed(c):
                    pre |= 1 << index[_fk(_inst(c, b))]   # '$new'(Name) included
            formula = _and([self._formula_of(c, b) for c in complex_])
            if formula is False:
                continue
            delete = add = 0
            dl = [_inst(d, b) for d in op.delete]
            al = [_inst(a, b) for a in op.add]
            for d in dl:
                delete |= 1 << index[_fk(d)]
            for a in al:
                add |= 1 << index[_fk(a)]
            for v in op.fresh_vars:
                name = b[id(v)]
                delete |= 1 << index[(NEW, (name,))]
                nxt = self._next_pool(name, pool)
                if nxt is not None:
                    add |= 1 << index[(NEW, (nxt,))]
            neg, nogoods, other = _classify(formula)
            pre |= _classify_pos(formula)
            if pre & neg:
                continue
            ops.append(GroundOp(inst, op, pre, neg, tuple(nogoods), tuple(other), delete, add, op.cost, dl, al))
        init_bits = 0
        for f in init:
            init_bits |= 1 << index[_fk(f)]
        if pool:
            init_bits |= 1 << index[(NEW, (pool[0],))]
        task = GroundTask(facts + self._potential, ops, init_bits, hidden, pool, self.interchangeable)
        task.deferred = ((1 << len(self._potential)) - 1) << len(facts)
        return task

    def _potential_fact(self, term: Any, b: dict[int, Any]) -> int:
        """The fact id of a deferred literal's instance, made a fact of the
        task (after the reached ones) the first time it is met."""
        fact = _inst(term, b)
        if variables_of(fact):
            raise Undeferrable(f"{writeq(resolve(fact))} has variables only the facts could bind")
        key = _fk(fact)
        i = self._index.get(key)
        if i is None:
            i = self._index[key] = len(self._index)
            self._potential.append(fact)
        return i

    def _formula_of(self, c: Cond, b: dict[int, Any]) -> Any:
        """_formula, memoized on the values of the condition's own variables
        (instances that differ elsewhere share it: one per component, say)."""
        vs = self._vars.get(id(c))
        if vs is None:
            vs = self._vars[id(c)] = (c, [id(v) for v in variables_of(c.term)])
        key = (id(c), tuple(b.get(v) for v in vs[1]))
        hit = self._formulas.get(key)
        if hit is None:
            hit = self._formulas[key] = self._formula(c, b)
        return hit

    def _formula(self, c: Cond, b: dict[int, Any]) -> Any:
        """The ground formula of a condition under a binding; its free variables
        are existential (negation as failure), grounded over the reached facts."""
        t = type(c)
        if t is Lit:
            term = c.term
            if self.is_fluent(term):
                changed = self.is_changed(term)
                if not changed and functor_key(term) in self.deferred:
                    return self._potential_fact(term, b)
                facts = self._reached if changed else self.constants
                if not changed:
                    return any(True for _ in self.matches(term, b, facts))
                return _or([self._index[_fk(f)] for _, f in self.matches(term, b, facts)])
            self._cond = term
            return bool(self.static_solutions(term, b))
        if t is Not:
            return _not(self._formula(c.body, b))
        if t is And:
            return _or([_and(parts) for parts in self._conj(list(c.items), b)])
        if t is All:
            items = to_list(resolve(substitute(c.items, b)))
            if items is None:
                raise GroundingError(
                    f"{frame_location(self.engine, self._frame, 'op_functionality')}: operator {self._frame}: "
                    f"the list of {writeq(resolve(c.term))} is not bound by the conditions before it")
            parts = []
            for x in items:
                nb = dict(b)
                nb[id(deref(c.var))] = x
                parts.append(self._formula(c.body, nb))
            return _and(parts)
        if t is Implies:
            ante = list(c.ante.items) if type(c.ante) is And else [c.ante]
            return _not(_or([_and(parts) for parts in self._conj(ante + [Not(c.cons, None)], b)]))
        return _or([self._formula(c.left, b), self._formula(c.right, b)])

    def _conj(self, items: list[Cond], b: dict[int, Any]) -> Iterator[list[Any]]:
        """The ground conjunctions a written-order conjunction stands for, one
        per way its positive literals bind their variables."""
        if not items:
            yield []
            return
        c, rest = items[0], items[1:]
        if type(c) is Lit:
            term = c.term
            if self.is_fluent(term):
                changed = self.is_changed(term)
                if not changed and functor_key(term) in self.deferred:
                    fact = self._potential_fact(term, b)
                    for tail in self._conj(rest, b):
                        yield [fact] + tail
                    return
                facts = self._reached if changed else self.constants
                for nb, f in self.matches(term, b, facts):
                    for tail in self._conj(rest, nb):
                        yield ([self._index[_fk(f)]] if changed else []) + tail
                return
            self._cond = term
            for nb in self.static_solutions(term, b):
                for tail in self._conj(rest, nb):
                    yield tail
            return
        head = self._formula(c, b)
        if head is False:
            return
        for tail in self._conj(rest, b):
            yield [head] + tail


def _classify_pos(f: Any) -> int:
    out = 0
    for p in (f[1] if type(f) is tuple and f[0] == "and" else (f,)):
        if type(p) is int:
            out |= 1 << p
    return out


def _classify(f: Any) -> tuple[int, list[int], list[Any]]:
    """A formula as (negative mask, nogood masks, other formulas); its positive
    facts are read by _classify_pos."""
    neg = 0
    nogoods: list[int] = []
    other: list[Any] = []
    if f is True:
        return 0, [], []
    for p in (f[1] if type(f) is tuple and f[0] == "and" else (f,)):
        if type(p) is int:
            continue
        if type(p) is tuple and p[0] == "not":
            body = p[1]
            if type(body) is int:
                neg |= 1 << body
                continue
            if type(body) is tuple and body[0] == "and" and all(type(x) is int for x in body[1]):
                m = 0
                for x in body[1]:
                    m |= 1 << x
                nogoods.append(m)
                continue
            if type(body) is tuple and body[0] == "or":
                # not(A or B or ...) = not A and not B ...
                for x in body[1]:
                    if type(x) is int:
                        neg |= 1 << x
                    elif type(x) is tuple and x[0] == "and" and all(type(y) is int for y in x[1]):
                        m = 0
                        for y in x[1]:
                            m |= 1 << y
                        nogoods.append(m)
                    else:
                        other.append(_not(x))
                continue
        other.append(p)
    return neg, nogoods, other


class _FactIndex:
    """Ground facts by predicate and first argument."""

    def __init__(self, facts: Iterable[Any]) -> None:
        self._all: dict[Any, Any] = {}     # _fk(fact) -> fact: tuple keys compare in C
        self._by: dict[tuple[str, int], tuple[list, dict]] = {}
        for f in facts:
            self.add(f)

    @property
    def size(self) -> int:
        return len(self._all)

    def add(self, f: Any) -> None:
        k = _fk(f)
        if k in self._all:
            return
        self._all[k] = f
        key = functor_key(f)
        entry = self._by.get(key)
        if entry is None:
            entry = self._by[key] = ([], {})
        entry[0].append(f)
        if type(f) is Struct and f.args:
            entry[1].setdefault(f.args[0], []).append(f)

    def contains(self, f: Any) -> bool:
        return _fk(f) in self._all

    def has(self, key: tuple[str, int]) -> bool:
        return key in self._by

    def all(self) -> list[Any]:
        return list(self._all.values())

    def candidates(self, key: tuple[str, int], first: Any) -> list[Any]:
        entry = self._by.get(key)
        if entry is None:
            return []
        if first is None or type(first) is Var:
            return entry[0]
        return entry[1].get(first, [])




def _fk(f: Any) -> Any:
    """A ground fact as a dict key: (name, args) tuples hash and compare in C
    (atoms by identity), where Struct keys compare through term_equal."""
    return (f.name, f.args) if type(f) is Struct else f


def _walk(t: Any, b: dict[int, Any]) -> Any:
    t = deref(t)
    if type(t) is Var:
        return b.get(id(t), t)
    return t


def match_ground(pattern: Any, fact: Any, b: dict[int, Any]) -> dict[int, Any] | None:
    """Extend binding b (id(var) -> ground term, copied on write) so that the
    pattern with b applied equals the ground term; None if it cannot."""
    out = b
    stack = [(pattern, fact)]
    while stack:
        p, g = stack.pop()
        p = deref(p)
        if type(p) is Var:
            bound = out.get(id(p))
            if bound is None:
                if out is b:
                    out = dict(b)
                out[id(p)] = g
            elif bound != g:
                return None
        elif type(p) is Struct:
            if type(g) is not Struct or g.name != p.name or len(g.args) != len(p.args):
                return None
            stack.extend(zip(p.args, g.args))
        elif p is not g and p != g:
            return None
    return out


def _text(t: Any) -> str:
    """A deterministic sort key for ground terms (cheaper than writeq)."""
    if type(t) is Struct:
        return t.name + "(" + ",".join(_text(a) for a in t.args) + ")"
    if type(t) is Atom:
        return t.name
    return repr(t)


def _inst(t: Any, b: dict[int, Any]) -> Any:
    """`t` with the binding applied and resolved (flat literals without a walk)."""
    t = deref(t)
    if type(t) is Struct:
        out = []
        for a in t.args:
            a = deref(a)
            ta = type(a)
            if ta is Var:
                a = b.get(id(a), a)
                if type(a) is Var or type(a) is Struct:
                    return resolve(substitute(t, b))
            elif ta is Struct:
                return resolve(substitute(t, b))
            out.append(a)
        return Struct(t.name, tuple(out))
    return t


def _shape(t: Any) -> Any:
    """A hashable key of a term up to variable renaming."""
    names: dict[int, int] = {}

    def walk(x: Any) -> Any:
        x = deref(x)
        if type(x) is Var:
            return ("$v", names.setdefault(id(x), len(names)))
        if type(x) is Struct:
            return (x.name,) + tuple(walk(a) for a in x.args)
        return x
    return walk(t)


def _functionality(op: Operator) -> Any:
    """The operator's own (detached) terms, shared variables: template and conditions."""
    from recall.lang.terms import mklist
    return mklist([op.template, mklist(op.info), mklist(op.keep), mklist(op.delete), mklist(op.add)])
