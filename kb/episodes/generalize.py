"""Deductive generalization of a recovery episode (§3.2), after PLANEX and EBL.

The demonstration is replayed from the failure state. Each step is proved
twice, in parallel: the concrete proof (the operator's Info, Keep and Del
conditions against the current state and the static kb) and the general one
(a fresh copy of the same operator). Every fact the concrete proof uses has
a provenance -- the failure state, the static kb, or the Add list of an
earlier step -- and the general literal is unified with the general form of
that provenance:

* a fact of the failure state or of the static kb is generalized once, each
  constant occurrence becoming its own variable, and that one general fact
  serves every step that uses it;
* a fact added by an earlier step is that step's general Add literal.

The unifications are the restrictions the proof imposes: at the end each
constant of the episode, wherever it plays one role, is one variable. The
failed operation and the diagnosis are linked the same way (their
conditions, proved in the failure state), so the key shares its variables
with the plan. Initial conditions are the facts of the failure state the
plan needs, as the general proof has them.
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from recall.kb.conditions import All, And, Cond, Implies, Lit, Not, parse, to_goal
from recall.kb.episodes.situations import Situation, SituationError
from recall.kb.operators import Operator, translate
from recall.kb.planning.planner import Domain
from recall.kb.state import State
from recall.lang import writeq
from recall.lang.terms import (
    NIL,
    Atom,
    PString,
    Struct,
    Var,
    copy_term,
    deref,
    functor_key,
    mklist,
    resolve,
    substitute,
    to_list,
    variables_of,
)


class DemonstrationError(SituationError):
    """The demonstration does not prove: the first failing step and its unmet condition."""

    def __init__(self, step: int, op: Any, message: str) -> None:
        self.step = step
        self.op = op
        super().__init__(f"demonstration step {step} {writeq(op)}: {message}")


@dataclass
class Generalized:
    fop: Any                       # general failed operation
    fdg: Any                       # general diagnosis
    plan: list[Any]                # general operations, variables shared with the key
    concrete: list[Any]            # the demonstration, ground
    initial: list[Any]             # general facts of the failure state the plan needs
    info: list[Any]                # general static facts the proof used
    constraints: list[Any]         # general negative conditions checked along the way
    var_of: dict[Any, list[Var]] = field(default_factory=dict)   # constant -> its general variables

    @property
    def key_vars(self) -> set[int]:
        return {id(v) for v in variables_of(Struct("k", (self.fop, self.fdg)))}


def variablize(t: Any) -> Any:
    """Every constant occurrence a new variable; list and compound structure kept."""
    t = deref(t)
    if type(t) is Struct:
        return Struct(t.name, tuple(variablize(a) for a in t.args))
    if t is NIL:
        return NIL
    return Var()


class _Linker:
    """Provenance of facts and the general terms they stand for."""

    def __init__(self, domain: Domain) -> None:
        self.domain = domain
        self.engine = domain.engine
        self.origin: dict[Any, Any] = {}        # fact -> general term (initial or an Add literal)
        self.initial_used: dict[Any, Any] = {}  # ground initial fact -> its general fact
        self.static: dict[Any, Any] = {}        # ground static fact -> its general fact
        self.constraints: list[Any] = []
        self.outer: set[int] = set()            # variables of the step's template and Info

    def start(self, state: State) -> None:
        self.origin = {}
        for f in state.facts:
            self.origin[f] = ("initial", f)

    def general_for(self, fact: Any) -> Any:
        src = self.origin.get(fact)
        if src is None:
            return None
        if type(src) is tuple and src and src[0] == "initial":
            g = self.initial_used.get(fact)
            if g is None:
                g = self.initial_used[fact] = variablize(fact)
            return g
        return src

    def is_fluent(self, t: Any) -> bool:
        t = deref(t)
        key = functor_key(t)
        return key in self.domain.fluents

    def link_literal(self, conc: Any, gen: Any) -> None:
        """`conc` is proved (bindings live): unify `gen` with its provenance."""
        inst = resolve(conc)
        if self.is_fluent(inst):
            g = self.general_for(inst)
            if g is not None:
                self.engine.unify(gen, g)
            return
        if variables_of(inst) or type(inst) not in (Struct, Atom):
            return
        key = functor_key(inst)
        if key in self.engine.preds and self.engine.preds[key].clauses:
            g = self.static.get(inst)
            if g is None:
                g = self.static[inst] = variablize(inst)
            self.engine.unify(gen, g)

    def link(self, conc: Any, gen: Any, state: State) -> None:
        """Walk a proved condition and its general twin together."""
        self.link_node(parse(conc), parse(gen), state)

    def link_node(self, c: Cond, g: Cond, state: State) -> None:
        if type(c) is And and type(g) is And:
            for ci, gi in zip(c.items, g.items):
                self.link_node(ci, gi, state)
            return
        if type(c) in (Not, Implies):
            self.constraints.append(g.term)
            return
        if type(c) is All and type(g) is All:
            self.link_all(c, g, state)
            return
        if type(c) is Lit:
            self.link_literal(c.term, g.term)

    def link_all(self, c: All, g: All, state: State) -> None:
        """all(X, List, Cond): link each element's proof of Cond."""
        self.constraints.append(g.term)
        elems = to_list(resolve(c.items)) or []
        gelems = to_list(deref(g.items))
        if gelems is None or len(gelems) != len(elems):
            return
        for elem, gelem in zip(elems, gelems):
            cc = _instantiate(c.body.term, {id(deref(c.var)): elem}, set())
            gc = _instantiate(g.body.term, {id(deref(g.var)): gelem}, self.outer)
            ccn, gcn = parse(cc), parse(gc)
            if type(ccn) is Implies and type(gcn) is Implies:
                for _ in self.solutions(ccn.ante.term, state):
                    self.link(ccn.ante.term, _instantiate(gcn.ante.term, {}, self.outer), state)
                continue
            for _ in self.solutions(cc, state):
                self.link(cc, gc, state)
                break

    def prove_keep(self, cond: Any, state: State) -> bool:
        """Prove `cond` once and keep its bindings (they are undone with the
        whole generalization's trail mark)."""
        with self.engine.overlay(state):
            return self.engine.prove(to_goal(parse(cond)))

    def solutions(self, cond: Any, state: State) -> Iterator[None]:
        with self.engine.overlay(state):
            for _ in self.engine.run(to_goal(parse(cond))):
                yield None


def _instantiate(t: Any, mapping: dict[int, Any], outer: set[int]) -> Any:
    """`t` with the variables in `mapping` replaced, the `outer` variables kept
    and the others -- the local variables of a quantified condition --
    renamed apart, so that each element gets its own."""
    kept = set(outer)
    for value in mapping.values():
        kept.update(id(v) for v in variables_of(value))
    t = substitute(t, mapping)
    keep: dict[int, Any] = {}
    for v in variables_of(t):
        if id(v) in kept:
            keep[id(v)] = v
    return copy_term(t, keep)




def _prove_step(domain: Domain, state: State, op: Any, operator: Operator) -> tuple[list, list] | None:
    """Unify `op` with a fresh copy of the operator and prove its conditions;
    returns the (conc, gen) functionality pair with the proof's bindings live
    on the trail, or None."""
    e = domain.engine
    conc = to_list(operator.functionality())
    if not e.unify(conc[0], op):
        return None
    conds = mklist(to_list(conc[1]) + to_list(conc[2]) + to_list(conc[3]))
    with e.overlay(state):
        if e.prove(translate(conds)):          # keep the bindings of the first proof
            return conc, to_list(operator.functionality())
    return None


def generalize(domain: Domain, situation: Situation, plan: list[Any]) -> Generalized:
    """Generalize a validated recovery plan of `situation`."""
    e = domain.engine
    linker = _Linker(domain)
    state = situation.failure
    linker.start(state)
    mark = len(e.trail)
    try:
        # -- the key: failed operation and diagnosis, linked to the failure state
        fop_conc, fop_gen, fdg_gen = _link_key(domain, linker, situation)
        general_plan: list[Any] = []
        concrete_plan: list[Any] = []
        for i, op in enumerate(plan, 1):
            op = resolve(op)
            check, step = domain.check_step(state, op)
            if not check.ok:
                raise DemonstrationError(i, op, check.message)
            proved = _prove_step(domain, state, op, step.operator)
            if proved is None:
                raise DemonstrationError(i, op, "preconditions do not prove")
            conc, gen = proved
            linker.outer = {id(v) for v in variables_of(Struct("o", (gen[0], gen[1])))}
            for k in (1, 2, 3):
                linker.link(conc[k], gen[k], state)
            # the general twin of the operation's template arguments
            general_plan.append(gen[0])
            concrete_plan.append(op)
            new_state = domain.apply(state, step)
            for f in step.delete:
                linker.origin.pop(f, None)
            gen_adds = to_list(deref(gen[4])) or []
            conc_adds = [resolve(a) for a in to_list(deref(conc[4])) or []]
            for ca, ga in zip(conc_adds, gen_adds):
                linker.origin[ca] = ga
            state = new_state
        result = _detach(fop_gen, fdg_gen, general_plan, concrete_plan, linker, fop_conc, situation)
    finally:
        e.undo_to(mark)
    return result


def _link_key(domain: Domain, linker: _Linker, situation: Situation) -> tuple[Any, Any, Any]:
    e = domain.engine
    failed = situation.failed_op
    operator = domain.by_key.get((failed.name, len(failed.args)))
    if operator is None:
        raise SituationError(f"no operator for the failed operation {writeq(failed)}")
    conc = to_list(operator.functionality())
    gen = to_list(operator.functionality())
    e.unify(conc[0], failed)
    state = situation.failure
    # Each condition on its own: the diagnosis makes some of them false.
    linker.outer = {id(v) for v in variables_of(Struct("o", (gen[0], gen[1])))}
    for k in (1, 2, 3):
        for cc, gc in zip(to_list(conc[k]), to_list(gen[k])):
            if linker.prove_keep(cc, state):
                linker.link(cc, gc, state)
    # The diagnosis: its template, linked through its add list and conditions.
    d, o, dl, al = Var(), Var(), Var(), Var()
    gd = None
    for _ in e.run(Struct("failure_diagnosis", (d, o, dl, al))):
        cand = resolve(Struct("dg", (d, o, dl, al)))
        mark = len(e.trail)
        probe = copy_term(cand)
        if e.unify(probe.args[0], situation.diagnosis) and e.unify(probe.args[1], failed):
            e.undo_to(mark)
            gd = cand
            break
        e.undo_to(mark)
    if gd is None:
        raise SituationError(f"no failure_diagnosis/4 for {writeq(situation.diagnosis)}")
    gdiag, gop, gdel, gadd = gd.args
    e.unify(gop, gen[0])
    concd = copy_term(gd)
    e.unify(concd.args[0], situation.diagnosis)
    e.unify(concd.args[1], failed)
    for ca, ga in zip(to_list(concd.args[3]) or [], to_list(gadd) or []):
        linker.link_literal(ca, ga)
    gconds = None
    if ("diagnosis_condition", 2) in e.preds:
        gc_var = Var()
        for _ in e.run(Struct("diagnosis_condition", (gdiag, gc_var))):
            gconds = resolve(gc_var)
            break
        # diagnosis_condition shares the diagnosis' variables: prove the concrete copy
        cc_var = Var()
        cc = None
        for _ in e.run(Struct("diagnosis_condition", (situation.diagnosis, cc_var))):
            cc = resolve(cc_var)
            break
        if gconds is not None and cc is not None and linker.prove_keep(cc, state):
            linker.link(cc, gconds, state)
    return conc[0], gen[0], gdiag


def _detach(fop: Any, fdg: Any, plan: list[Any], concrete: list[Any], linker: _Linker,
            fop_conc: Any, situation: Situation) -> Generalized:
    """Copy everything out of the trail as one term, so variables stay shared."""
    initial = list(linker.initial_used.values())
    info = list(linker.static.values())
    whole = Struct("g", (fop, fdg, mklist(plan), mklist(initial), mklist(info), mklist(linker.constraints)))
    whole = copy_term(resolve(whole))
    fop, fdg, gplan, ginit, ginfo, gcons = whole.args
    gplan_l = to_list(gplan)
    var_of: dict[Any, list[Var]] = {}
    pairs = list(zip(concrete, gplan_l)) + [(situation.failed_op, fop), (situation.diagnosis, fdg)]
    pairs += list(zip(linker.static.keys(), to_list(ginfo)))
    for c, g in pairs:
        _collect(c, g, var_of)
    return Generalized(fop, fdg, gplan_l, concrete, to_list(ginit), to_list(ginfo), to_list(gcons), var_of)


def _collect(c: Any, g: Any, var_of: dict[Any, list[Var]]) -> None:
    c, g = deref(c), deref(g)
    if type(g) is Var:
        if type(c) in (Atom, int, float, PString) and c is not NIL:
            lst = var_of.setdefault(c, [])
            if not any(v is g for v in lst):
                lst.append(g)
        return
    if type(c) is Struct and type(g) is Struct and len(c.args) == len(g.args):
        for a, b in zip(c.args, g.args):
            _collect(a, b, var_of)
