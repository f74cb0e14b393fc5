"""PDDL export of the kb's operators and a problem, for other planners.

The domain is typed ADL: one action per task-level operator, its Info, Keep
and Del as the precondition (static Info literals become static predicates,
all/3 becomes forall over a list-membership predicate, implications become
imply, non-template variables exists), Del and Add as the effect. Types come
from the fluent/1 and static/1 signatures (vocabulary.kb). A static argument
of type list(T) becomes a membership predicate NAME_lK (the scalar arguments
plus one element); `term` arguments (poses) are left out. The kb type
`object` (a physical part) is written `item`, since `object` is PDDL's root.

A template variable that no condition binds (feed_part's Obj) becomes a
parameter that must be an unused name: `(fresh ?obj)` in the precondition,
`(not (fresh ?obj))` in the effect, and the problem provides obj_1..obj_K.

`strips=True` grounds what STRIPS planners (pyperplan) cannot read:
  * negative conditions on fluents no operator adds and that are false at
    the start (breakdowns, defective) are always true and are dropped, and so
    are implications whose consequent is always true;
  * other negative conditions use a complement predicate not_F, kept in step
    by every effect on F and listed in the initial state;
  * an action whose quantified conditions range over a static list is split
    per ground static fact (per component): `assemble__C` pins its
    variables with is__C predicates and spells the quantifier out; the plan
    maps back by dropping the suffix after "__";
  * exists over static literals becomes extra parameters.

Every condition, action and section is built as an s-expression (sexpr.py:
tuples of names that _pname/_atom already escaped, Blocks for the parts laid
out one item a line) and sexpr.write prints the files, so the parentheses
and the layout are decided in one place.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recall.kb.conditions import All, And, Cond, Implies, Lit, Not, Or, is_literal, negated, parse
from recall.kb.operators import Operator
from recall.kb.planning.estimates import fluent_for
from recall.kb.planning.planner import Domain, PlanningError, domain_for, problem_of
from recall.kb.planning.sexpr import Block, Sexp, write
from recall.lang import Engine, writeq
from recall.lang.terms import Atom, Struct, Var, deref, functor_key, resolve, substitute, to_list, variables_of

PDDL_RENAME = {"object": "item"}


def _pname(s: str) -> str:
    s = s.replace("'", "")
    return PDDL_RENAME.get(s, s)


def _atom(t: Any) -> str:
    t = deref(t)
    if type(t) is Atom:
        return t.name
    return writeq(t)


def _signatures(engine: Engine, pred: str) -> dict[tuple[str, int], tuple[str, ...]]:
    out: dict[tuple[str, int], tuple[str, ...]] = {}
    if (pred, 1) not in engine.preds:
        return out
    for sol in engine.solve_text(f"{pred}(S)"):
        t = sol["S"]
        if type(t) is Struct:
            out[(t.name, len(t.args))] = tuple(writeq(a) for a in t.args)
    return out


def _list_elem(ty: str) -> str | None:
    if ty.startswith("list(") and ty.endswith(")"):
        return ty[5:-1]
    return None


@dataclass
class _Ctx:
    names: dict[int, str]
    types: dict[int, str]
    lists: dict[int, tuple[str, list[Any], str]] = field(default_factory=dict)  # list var -> (pred, scalar args, elem type)
    counter: itertools.count = field(default_factory=lambda: itertools.count(1))

    def var(self, v: Var) -> str:
        n = self.names.get(id(v))
        if n is None or n == "_":
            n = f"v{next(self.counter)}"
            self.names[id(v)] = n
        return "?" + n.lower()


class Exporter:
    def __init__(self, engine: Engine, strips: bool = False) -> None:
        self.engine = engine
        self.domain: Domain = domain_for(engine)
        self.strips = strips
        self.fluents = _signatures(engine, "fluent")
        self.statics = _signatures(engine, "static")
        added = set()
        for op in self.domain.operators:
            for a in op.add:
                a = deref(a)
                added.add(functor_key(a))
        self.added = added

    # -- types -----------------------------------------------------------------
    def _types_of(self, op: Operator) -> dict[int, str]:
        types: dict[int, str] = {}

        def walk(c: Any) -> None:
            c = deref(c)
            if type(c) is not Struct:
                return
            key = (c.name, len(c.args))
            sig = self.fluents.get(key) or self.statics.get(key)
            if sig is not None:
                for a, ty in zip(c.args, sig):
                    a = deref(a)
                    if type(a) is Var and id(a) not in types and _list_elem(ty) is None and ty != "term":
                        types[id(a)] = ty
                return
            for a in c.args:
                walk(a)

        for c in op.info + op.keep + op.delete + op.add:
            walk(c)
        # quantified variables over lists get the list's element type
        for c in op.info:
            c = deref(c)
            sig = self.statics.get((c.name, len(c.args))) if type(c) is Struct else None
            if sig:
                for a, ty in zip(c.args, sig):
                    a = deref(a)
                    el = _list_elem(ty)
                    if el and type(a) is Var:
                        types[("list", id(a))] = el  # type: ignore[index]
        return types

    # -- conditions --------------------------------------------------------------
    def _lit(self, c: Any, ctx: _Ctx) -> Sexp:
        c = deref(c)
        if type(c) is Atom:
            return (c.name,)
        key = (c.name, len(c.args))
        sig = self.statics.get(key)
        args = []
        for i, a in enumerate(c.args):
            if sig is not None and (sig[i] == "term" or _list_elem(sig[i])):
                continue
            a = deref(a)
            args.append(ctx.var(a) if type(a) is Var else _atom(a))
        return (c.name, *args)

    def _always_true_negation(self, g: Any) -> bool:
        g = deref(g)
        key = functor_key(g)
        return key in self.fluents and key not in self.added and not any(
            (f.name, len(f.args)) == key for f in self._init_facts if type(f) is Struct)

    def _cond(self, c: Any, ctx: _Ctx, bound: set[int]) -> Sexp | None:
        """PDDL for a condition; None when it is always true (strips)."""
        return self._node(c if isinstance(c, Cond) else parse(c), ctx, bound)

    def _node(self, c: Cond, ctx: _Ctx, bound: set[int]) -> Sexp | None:
        if type(c) is And:
            parts = [p for p in (self._node(x, ctx, bound) for x in c.items) if p is not None]
            if not parts:
                return None
            return parts[0] if len(parts) == 1 else ("and", *parts)
        if type(c) is Or:
            left, right = self._node(c.left, ctx, bound), self._node(c.right, ctx, bound)
            if left is None or right is None:
                return None
            return ("or", left, right)
        if type(c) is Not:
            g = c.body
            if type(g) is Lit:
                if self.strips and self._always_true_negation(g.term):
                    return None
                t = deref(g.term)
                if self.strips and type(t) is Struct and (t.name, len(t.args)) in self.fluents:
                    return self._lit(Struct("not_" + t.name, t.args), ctx)
            inner = self._node(g, ctx, bound)
            return ("not", inner if inner is not None else ("and",))
        if type(c) is All:
            x, lst = deref(c.var), deref(c.items)
            info = ctx.lists.get(id(lst))
            if info is None:
                raise PlanningError(f"all/3 over {writeq(lst)}: the list is not bound by a static Info literal")
            pred, scalars, elem = info
            if self.strips and isinstance(scalars, list) and scalars and scalars[0] == "$ground":
                # grounded: spell out the members
                parts = []
                for m in scalars[1]:
                    p = self._cond(substitute(c.body.term, {id(x): m}), ctx, bound)
                    if p is not None:
                        parts.append(p)
                if not parts:
                    return None
                return parts[0] if len(parts) == 1 else ("and", *parts)
            ctx.types[id(x)] = elem
            xv = ctx.var(x)
            inner = self._node(c.body, ctx, bound | {id(x)})
            if inner is None:
                return None
            member = (pred, *scalars, xv)
            return ("forall", (xv, "-", _pname(elem)), ("imply", member, inner))
        if type(c) is Implies:
            ante = c.ante.term
            free = [v for v in variables_of(ante) if id(v) not in bound]
            b2 = bound | {id(v) for v in variables_of(ante)}
            rhs = self._node(c.cons, ctx, b2)
            if rhs is None:
                return None
            lhs = self._node(c.ante, ctx, b2)
            body = ("imply", lhs, rhs) if lhs is not None else rhs
            if free:
                return ("forall", _typed([(ctx.var(v), _pname(ctx.types.get(id(v), "object"))) for v in free]), body)
            return body
        return self._lit(c.term, ctx)

    # -- actions ------------------------------------------------------------------
    def _action(self, op: Operator, pins: dict[int, Any] | None = None, suffix: str = "",
                ground_lists: dict[int, list[Any]] | None = None) -> Block:
        ctx = _Ctx(dict(op.varnames), {})
        types = self._types_of(op)
        ctx.types.update({k: v for k, v in types.items() if isinstance(k, int)})
        tmpl = deref(op.template)
        params = []
        for v in variables_of(tmpl):
            if any(p == ctx.var(v) for p, _ in params):
                continue
            params.append((ctx.var(v), _pname(ctx.types.get(id(v), "object"))))
        tmpl_ids = {id(v) for v in variables_of(tmpl)}
        bound = set(tmpl_ids)
        pre: list[Sexp] = []
        for v in variables_of(tmpl):
            if id(v) in op.fresh:
                pre.append(("fresh", ctx.var(v)))
        if pins:
            for vid, const in pins.items():
                pre.append((f"is__{_atom(const)}", f"?{ctx.names[vid].lower()}"))
        exist: list[tuple[str, str]] = []
        # Info: static literals (with list arguments recorded), fluents as is
        for c in op.info:
            c = deref(c)
            key = (c.name, len(c.args)) if type(c) is Struct else None
            sig = self.statics.get(key) if key else None
            if sig:
                scalars = []
                for a, ty in zip(c.args, sig):
                    a = deref(a)
                    if ty == "term" or _list_elem(ty):
                        continue
                    scalars.append(ctx.var(a) if type(a) is Var else _atom(a))
                for i, (a, ty) in enumerate(zip(c.args, sig)):
                    a = deref(a)
                    el = _list_elem(ty)
                    if el and type(a) is Var:
                        if ground_lists and id(a) in ground_lists:
                            ctx.lists[id(a)] = (f"{c.name}_l{i + 1}", ["$ground", ground_lists[id(a)]], el)
                        else:
                            ctx.lists[id(a)] = (f"{c.name}_l{i + 1}", scalars, el)
            for v in variables_of(c):
                if id(v) not in bound and not (sig and _is_list_or_term_var(c, v, sig)):
                    exist.append((ctx.var(v), _pname(ctx.types.get(id(v), "object"))))
                    bound.add(id(v))
            p = self._cond(c, ctx, bound)
            if p is not None:
                pre.append(p)
        for c in op.keep + op.delete:
            for v in variables_of(deref(c)) if is_literal(c) else []:
                if id(v) not in bound:
                    exist.append((ctx.var(v), _pname(ctx.types.get(id(v), "object"))))
                    bound.add(id(v))
            p = self._cond(c, ctx, bound)
            if p is not None:
                pre.append(p)
        eff: list[Sexp] = []
        for c in op.delete:
            eff.append(("not", self._lit(c, ctx)))
            if self.strips and self._needs_complement(c):
                eff.append(self._lit(Struct("not_" + deref(c).name, deref(c).args), ctx))
        for c in op.add:
            eff.append(self._lit(c, ctx))
            if self.strips and self._needs_complement(c):
                eff.append(("not", self._lit(Struct("not_" + deref(c).name, deref(c).args), ctx)))
        for v in variables_of(tmpl):
            if id(v) in op.fresh:
                eff.append(("not", ("fresh", ctx.var(v))))
        if exist and self.strips:
            params += exist
            exist = []
        pre = [x for p in pre for x in _conjuncts(p)]
        precond: Sexp = pre[0] if len(pre) == 1 else ("and", *pre)
        if exist:
            precond = ("exists", _typed(exist), precond)
        return Block((":action", tmpl.name + suffix),
                     ((":parameters", _typed(params)), (":precondition", precond), (":effect", ("and", *eff))),
                     hang=True)

    def _needs_complement(self, c: Any) -> bool:
        c = deref(c)
        key = functor_key(c)
        return key in self._negated

    # -- the files -----------------------------------------------------------------
    def export(self, problem: str, initial: Any = None, goal: Any = None,
               extra_goal: list[Sexp] | None = None, new_objects_goal: Any = None,
               forbidden: dict[tuple[str, int], list[Any]] | None = None) -> tuple[str, str]:
        """The domain and problem texts; `initial`/`goal` replace the named
        problem's (a recovery problem), `extra_goal` adds PDDL goal conditions;
        the new-object names are as many as the planner's pool for
        `new_objects_goal` (default: the goal). `forbidden` lists, per fluent,
        ground facts none of which may hold at the end: written as one derived
        predicate per fluent (an existential over a static list of the facts),
        so that a planner's translator does not multiply the negations out."""
        if initial is None:
            init_state, goal = problem_of(self.engine, self.domain, problem)
        else:
            init_state = initial
        self._init_facts = list(init_state.facts)
        static_facts = self._static_facts()
        # fluents used negatively (complements needed in strips mode)
        self._negated: set[tuple[str, int]] = set()
        if self.strips:
            for op in self.domain.operators:
                for c in op.keep + op.delete + op.info:
                    for g in negated(parse(c)):
                        g = deref(g)
                        k = functor_key(g)
                        if k in self.fluents and not self._always_true_negation(g):
                            self._negated.add(k)
        actions: list[Block] = []
        for op in self.domain.operators:
            if self.strips and self._has_list_quantifier(op):
                actions.extend(self._split(op, static_facts))
            else:
                actions.append(self._action(op))
        n_fresh = self.domain.new_objects(goal if new_objects_goal is None else new_objects_goal)
        first = self.domain.next_fresh(init_state)     # after the obj_N the state already has
        fresh_objs = [f"obj_{i}" for i in range(first, first + n_fresh)]
        objects: dict[str, str] = {}
        facts_pddl: list[Sexp] = []

        def note(name: str, ty: str) -> None:
            if ty == "term" or _list_elem(ty):
                return
            objects.setdefault(name, _pname(ty))

        for f in sorted(init_state.facts, key=writeq):
            facts_pddl.append(self._fact(f, self.fluents, note))
        for f in static_facts:
            facts_pddl.extend(self._static_fact_lines(f, note))
        for o in fresh_objs:
            objects.setdefault(o, "item")
            facts_pddl.append(("fresh", o))
        goal_items = to_list(goal)
        goal_pddl = [self._fact(g, self.fluents, note) for g in goal_items] + list(extra_goal or [])
        derived_preds: list[Sexp] = []
        axioms: list[Sexp] = []
        for (name, arity), facts in sorted((forbidden or {}).items()):
            if not facts or self.strips:
                continue
            sig = self.fluents[(name, arity)]
            vs = tuple(f"?x{i}" for i in range(arity))
            typed_vs = _typed([(v, _pname(t)) for v, t in zip(vs, sig)])
            forbidden_p, holds_p = f"forbidden__{name}", f"holds_forbidden__{name}"
            derived_preds += [(forbidden_p, *typed_vs), (holds_p,)]
            axioms.append((":derived", (holds_p,), ("exists", typed_vs, ("and", (forbidden_p, *vs), (name, *vs)))))
            for f in sorted(facts, key=writeq):
                facts_pddl.append((forbidden_p, *(_atom(a) for a in f.args)))
            goal_pddl.append(("not", (holds_p,)))
        if self.strips:
            for key in sorted(self._negated):
                sig = self.fluents[key]
                pools = [[o for o, t in objects.items() if t == _pname(ty)] for ty in sig]
                for combo in itertools.product(*pools):
                    fact = Struct(key[0], tuple(Atom(x) for x in combo))
                    if fact not in init_state.facts:
                        facts_pddl.append(("not_" + key[0], *combo))
            for c in sorted(self._pinned_consts):
                facts_pddl.append((f"is__{c}", c))
        types = sorted(set(objects.values()) | {_pname(t) for s in list(self.fluents.values()) +
                                                 list(self.statics.values()) for t in s
                                                 if t != "term" and not _list_elem(t)}
                       | {_pname(_list_elem(t)) for s in self.statics.values() for t in s if _list_elem(t)})
        preds = self._predicates() + derived_preds
        reqs = [":strips", ":typing"] if self.strips else [":adl", ":typing"] + ([":derived-predicates"] if axioms else [])
        sections: list[Sexp] = [(":requirements", *reqs), (":types", *types, "-", "object"),
                                Block.of((":predicates",), preds), *axioms, *actions]
        by_type: dict[str, list[str]] = {}
        for o, t in objects.items():
            by_type.setdefault(t, []).append(o)
        consts: dict[str, list[str]] = {}
        if self.strips:
            for c, t in self._pinned_consts_types.items():
                consts.setdefault(t, []).append(c)
            by_type = {t: [o for o in os if o not in self._pinned_consts_types] for t, os in by_type.items()}
            by_type = {t: os for t, os in by_type.items() if os}
            sections.insert(2, Block((":constants",), tuple((*sorted(cs), "-", t) for t, cs in sorted(consts.items()))))
        dom = Block.of(("define", ("domain", f"recall_{problem}")), sections)
        objs = tuple((*sorted(os), "-", t) for t, os in sorted(by_type.items()))
        prob = Block.of(("define", ("problem", problem)),
                        [(":domain", f"recall_{problem}"), Block((":objects",), objs), Block.of((":init",), facts_pddl),
                         (":goal", ("and", *goal_pddl))])
        return write(dom) + "\n", write(prob) + "\n"

    def _predicates(self) -> list[Sexp]:
        out: list[Sexp] = []
        for (name, _), sig in sorted(self.fluents.items()):
            out.append(_pred_decl(name, sig))
            if self.strips and (name, len(sig)) in self._negated:
                out.append(_pred_decl("not_" + name, sig))
        for (name, _), sig in sorted(self.statics.items()):
            scal = [t for t in sig if t != "term" and not _list_elem(t)]
            out.append(_pred_decl(name, scal))
            for i, t in enumerate(sig):
                el = _list_elem(t)
                if el:
                    out.append(_pred_decl(f"{name}_l{i + 1}", scal + [el]))
        out.append(("fresh", "?o", "-", "item"))
        if self.strips:
            for c in sorted(self._pinned_consts_types):
                out.append((f"is__{c}", "?x", "-", self._pinned_consts_types[c]))
        return out

    def _fact(self, f: Any, sigs: dict, note: Any) -> Sexp:
        f = deref(f)
        if type(f) is Atom:
            return (f.name,)
        sig = sigs.get((f.name, len(f.args)), ())
        args = []
        for a, ty in zip(f.args, sig):
            note(_atom(a), ty)
            args.append(_atom(a))
        return (f.name, *args)

    def _static_facts(self) -> list[Any]:
        out = []
        for (name, arity) in sorted(self.statics):
            vs = tuple(Var() for _ in range(arity))
            goal = Struct(name, vs)
            if (name, arity) not in self.engine.preds:
                continue
            for _ in self.engine.run(goal):
                out.append(resolve(goal))
        return out

    def _static_fact_lines(self, f: Any, note: Any) -> list[Sexp]:
        sig = self.statics[(f.name, len(f.args))]
        scal = []
        for a, ty in zip(f.args, sig):
            if ty == "term" or _list_elem(ty):
                continue
            note(_atom(a), ty)
            scal.append(_atom(a))
        lines: list[Sexp] = [(f.name, *scal)]
        for i, (a, ty) in enumerate(zip(f.args, sig)):
            el = _list_elem(ty)
            if el:
                for m in to_list(a) or []:
                    note(_atom(m), el)
                    lines.append((f"{f.name}_l{i + 1}", *scal, _atom(m)))
        return lines

    # -- strips splitting ---------------------------------------------------------
    _pinned_consts: set = set()
    _pinned_consts_types: dict = {}

    def _has_list_quantifier(self, op: Operator) -> bool:
        return any(_list_vars_of(c, self.statics) for c in op.info)

    def _split(self, op: Operator, static_facts: list[Any]) -> list[Block]:
        """One action per ground instance of the static Info literals that bind lists."""
        if not hasattr(self, "_pc"):
            self._pinned_consts, self._pinned_consts_types, self._pc = set(), {}, True
        lits = [deref(c) for c in op.info if _list_vars_of(c, self.statics)]
        types = self._types_of(op)
        groundings: list[dict[int, Any]] = [{}]
        for lit in lits:
            facts = [f for f in static_facts if f.name == lit.name and len(f.args) == len(lit.args)]
            new = []
            for g in groundings:
                for f in facts:
                    m = dict(g)
                    ok = True
                    for a, b in zip(lit.args, f.args):
                        a = deref(a)
                        if type(a) is Var:
                            if id(a) in m and m[id(a)] != b:
                                ok = False
                                break
                            m[id(a)] = b
                        elif a != b:
                            ok = False
                            break
                    if ok:
                        new.append(m)
            groundings = new
        out = []
        lits_vars = {id(v) for c in lits for v in variables_of(c)}
        seen = set()
        for m in groundings:
            sig_lists = {}
            pins = {}
            for lit in lits:
                sig = self.statics[(lit.name, len(lit.args))]
                for a, ty in zip(lit.args, sig):
                    a = deref(a)
                    if type(a) is not Var:
                        continue
                    if _list_elem(ty):
                        sig_lists[id(a)] = to_list(m[id(a)])
                        for x in sig_lists[id(a)]:
                            self._pinned_consts_types.setdefault(_atom(x), _pname(_list_elem(ty)))
                    elif ty != "term" and id(a) in {id(v) for v in variables_of(op.template)}:
                        pins[id(a)] = m[id(a)]
                        self._pinned_consts.add(_atom(m[id(a)]))
                        self._pinned_consts_types[_atom(m[id(a)])] = _pname(types.get(id(a), "object"))
            key = tuple(sorted((k, _atom(v)) for k, v in pins.items()))
            if key in seen:
                continue
            seen.add(key)
            order = [v for v in variables_of(op.template) if id(v) in pins]
            suffix = "__" + "__".join(_atom(pins[id(v)]) for v in order)
            out.append(self._action(op, pins, suffix, sig_lists))
        _ = lits_vars
        return out


def _conjuncts(p: Sexp) -> list[Sexp]:
    """The conjuncts of (and A B ...) (recursively), or [p]: an action's
    precondition is one flat conjunction however its conditions nest."""
    if type(p) is tuple and p and p[0] == "and":
        return [x for q in p[1:] for x in _conjuncts(q)]
    return [p]


def _typed(pairs: list[tuple[str, str]]) -> tuple[str, ...]:
    """A typed variable list, ?a - t ?b - u, flat as PDDL writes it."""
    return tuple(x for n, t in pairs for x in (n, "-", t))


def _list_vars_of(c: Any, statics: dict) -> list[Any]:
    c = deref(c)
    if type(c) is not Struct:
        return []
    sig = statics.get((c.name, len(c.args)))
    if not sig:
        return []
    return [deref(a) for a, ty in zip(c.args, sig) if _list_elem(ty) and type(deref(a)) is Var]


def _is_list_or_term_var(c: Any, v: Var, sig: tuple) -> bool:
    for a, ty in zip(deref(c).args, sig):
        if deref(a) is v:
            return ty == "term" or _list_elem(ty) is not None
    return False


def _pred_decl(name: str, sig: Any) -> Sexp:
    return (name, *_typed([(f"?a{i}", _pname(t)) for i, t in enumerate(sig)]))


def write_pddl(engine: Engine, problem: str, outdir: str, strips: bool = False) -> tuple[Path, Path]:
    return _write(*Exporter(engine, strips).export(problem), outdir)


def _write(dom: str, prob: str, outdir: str) -> tuple[Path, Path]:
    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    dp, pp = out / "domain.pddl", out / "problem.pddl"
    dp.write_text(dom)
    pp.write_text(prob)
    return dp, pp


def write_recovery_problem(engine: Engine, situation: Any, goal: Any, outdir: str) -> tuple[Path, Path]:
    """The recovery problem of a failure situation, with recall's recovery
    goal (`goal`, an episodes.situations.RecoveryGoal) written out: the expected state's facts that name no object, the
    facts of the objects whose part type is not being replaced (where they
    were expected), every component the expected state has assembled, and
    no component represented by an unusable object (a ground negative goal,
    which planners handle better than a quantified one), no sound object of
    a replaced type that the expected state names left in a leftover place
    it is not expected in, and as many sound objects of a replaced type in a
    leftover place as the expected state leaves there (a spare put on the
    table for later). Leftovers and the stock of the replaced part types are
    free, as in recall; every plan this goal accepts, recall's accepts."""
    from recall.lang.terms import mklist
    domain = domain_for(engine)
    vocab = goal.vocab
    typed = {f.args[0]: f.args[1] for f in situation.expected.facts if type(f) is Struct and f.name == vocab.typed}
    unusable = {f.args[0] for f in situation.failure.facts if type(f) is Struct and f.name in vocab.unusable}
    keep = []
    for f in sorted(situation.expected.facts, key=writeq):
        objs = [a for a in f.args if a in typed] if type(f) is Struct else []
        if any(typed[o] in goal.types for o in objs):
            continue
        keep.append(f)
    rep, assembled = fluent_for(engine, "rep"), fluent_for(engine, "assembled")
    replace: list[Sexp] = [("not", (_pname(rep), _atom(f.args[0]), _atom(f.args[1])))
                           for f in sorted(situation.failure.facts, key=writeq)
                           if type(f) is Struct and f.name == rep and f.args[1] in unusable]
    extra: list[Sexp] = [(_pname(assembled), *(_atom(a) for a in f.args))
                         for f in sorted(situation.expected.facts, key=writeq)
                         if type(f) is Struct and f.name == assembled and f not in keep]
    # a sound object of a replaced type that the expected state names is no
    # leftover: it may not be left in a leftover place it is not expected in
    # (it goes back on, or into stock)
    task = domain.task(situation.failure, mklist(sorted(situation.expected.facts, key=writeq)))
    sound = {o for o, t in typed.items() if t in goal.types and o not in unusable}
    forbidden: dict[tuple[str, int], list[Any]] = {}
    for f in task.facts:
        if type(f) is Struct and f.name in vocab.leftover and f.args and f.args[0] in sound \
                and f not in situation.expected.facts:
            forbidden.setdefault((f.name, len(f.args)), []).append(f)
    # the sound objects of a replaced type that the expected state leaves in a
    # leftover place are wanted there by number, whichever objects they are
    left: dict[tuple, int] = {}
    for f in sorted(situation.expected.facts, key=writeq):
        if type(f) is Struct and f.name in vocab.leftover and f.args and f.args[0] in sound:
            key = (f.name, tuple(_atom(a) for a in f.args[1:]), _atom(typed[f.args[0]]))
            left[key] = left.get(key, 0) + 1
    unusable_names = sorted(vocab.unusable)
    for (name, rest, part), n in sorted(left.items()):
        vs = tuple(f"?s{i}" for i in range(n))
        conds: list[Sexp] = []
        for v in vs:
            conds.append((name, v, *rest))
            conds.append((vocab.typed, v, part))
            conds.extend(("not", (u, v)) for u in unusable_names)
        conds.extend(("not", ("=", a, b)) for i, a in enumerate(vs) for b in vs[i + 1:])
        extra.append(("exists", vs, ("and", *conds)))
    # recall compares the facts that name no object exactly: none may hold that the expected state lacks
    objects = set(typed) | {f.args[0] for f in situation.failure.facts if type(f) is Struct and f.name == vocab.typed}
    objects |= set(task.pool)
    for f in task.facts:
        if type(f) is Struct and f.name in domain.fluents_by_name and f not in goal.required \
                and not any(a in objects for a in f.args) and (f.name, len(f.args)) in domain.fluents:
            extra.append(("not", _ground_lit(f)))
    return _write(*Exporter(engine).export(str(situation.id), situation.failure, mklist(keep),
                                           replace + extra, new_objects_goal=mklist(sorted(situation.expected.facts,
                                                                                           key=writeq)),
                                           forbidden=forbidden), outdir)


def _ground_lit(f: Any) -> Sexp:
    f = deref(f)
    if type(f) is Atom:
        return (f.name,)
    return (f.name, *(_atom(a) for a in f.args))


def plan_from_pddl(lines: list[str]) -> list[str]:
    """A PDDL plan ("(assemble__C R T ...)" lines) as op strings."""
    out = []
    for line in lines:
        line = line.strip()
        if not line.startswith("(") or line.startswith(";"):
            continue
        parts = line.strip("()").split()
        name = parts[0].split("__")[0]
        out.append(f"{name}({','.join(parts[1:])})" if len(parts) > 1 else name)
    return out
