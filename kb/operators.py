"""Task-level operators read from the kb's frames and compiled for search.

An operator is a frame that `isa` tasklevel_operator, with `op_functionality`
[Template, Info, Keep, Del, Add] (paper Fig. 2), `op_cost` and
`get_op_expansion`. Loading checks the frames and reports bad ones with
file:line (`OperatorError`). For the search the preconditions (Info, Keep
and Del) are compiled into one Prolog clause per operator,

    '$recall_op'(Name, Template, DelList, AddList) :- Body.

in which the positive literals come first, ordered greedily so that each
next literal has as few unbound variables as possible (and a bound first
argument where the first-argument index helps), and each negation or
quantified condition follows as soon as the variables it shares with the
rest are bound. The conditions are read by kb.conditions (the language of
holds/1): not/1, all(X, List, Cond) and [A..] -> [B..] become negations as
failure.
"""
from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recall.kb.conditions import conj, is_literal, parse, to_goal
from recall.lang import Engine, RecallError, writeq
from recall.lang.frames import frame_store
from recall.lang.parse_cache import save_codes
from recall.lang.terms import (
    NIL,
    Atom,
    Struct,
    Var,
    copy_term,
    count_variables,
    deref,
    functor_key,
    mklist,
    resolve,
    to_list,
    variables_of,
)

OPERATOR_CLASS = "tasklevel_operator"
KNOWN_SLOTS = {"isa", "instance_of", "op_cost", "op_functionality", "get_op_expansion",
               "description"}
OP_PRED = "$recall_op"


class OperatorError(RecallError):
    """A bad operator definition in the kb (message has file:line)."""


@dataclass
class Operator:
    name: str                  # frame name
    template: Any              # detached term
    info: list[Any]
    keep: list[Any]
    delete: list[Any]
    add: list[Any]
    cost: float = 1
    expansion: str | None = None
    fresh: frozenset = field(default_factory=frozenset)   # ids of creation variables
    varnames: dict = field(default_factory=dict)          # id(var) -> source name

    @functools.cached_property
    def fresh_vars(self) -> list[Var]:
        """The template variables that name a new object (no condition binds them)."""
        return [v for v in variables_of(self.template) if id(v) in self.fresh]

    @property
    def key(self) -> tuple[str, int]:
        t = self.template
        return functor_key(t)

    def functionality(self) -> Any:
        """[Template, Info, Keep, Del, Add] as one fresh term (shared variables)."""
        t = Struct(".", (self.template, Struct(".", (mklist(self.info), Struct(".", (
            mklist(self.keep), Struct(".", (mklist(self.delete), Struct(".", (mklist(self.add), NIL))))))))))
        return copy_term(t, {})

    def __str__(self) -> str:
        return writeq(self.template)


# ---------------------------------------------------------------------------
# locating frames in their files, for messages
def frame_location(engine: Engine, frame: str, slot: str | None = None) -> str:
    store = frame_store(engine)
    f = store.frames.get(frame)
    source = f.source if f is not None else None
    if not source:
        return f"frame {frame}"
    try:
        lines = Path(source).read_text().splitlines()
    except OSError:
        return source
    start = None
    pat = re.compile(r"^\s*Frame\s*:\s*'?" + re.escape(frame) + r"'?\s*\{")
    for i, line in enumerate(lines):
        if pat.match(line):
            start = i
    if start is None:
        return source
    if slot is not None:
        spat = re.compile(r"^\s*'?" + re.escape(slot) + r"'?\s*:")
        for j in range(start + 1, len(lines)):
            if lines[j].strip().startswith("}"):
                break
            if spat.match(lines[j]):
                return f"{source}:{j + 1}"
    return f"{source}:{start + 1}"


def _is_callable(t: Any) -> bool:
    t = deref(t)
    return type(t) in (Struct, Atom)


def _cond_list(engine: Engine, frame: str, what: str, t: Any) -> list[Any]:
    items = to_list(deref(t))
    if items is None:
        raise OperatorError(f"{frame_location(engine, frame, 'op_functionality')}: operator {frame}: "
                            f"op_functionality: {what} must be a list of conditions, got {writeq(t)}")
    for c in items:
        if not _is_callable(c):
            raise OperatorError(f"{frame_location(engine, frame, 'op_functionality')}: operator {frame}: "
                                f"op_functionality: {what}: not a condition: {writeq(c)}")
    return items


def facts_of(engine: Engine, name: str, *args: Any) -> list[tuple]:
    """The resolved arguments of every proof of name(Args...), where an
    argument given as None is a fresh variable (no text to parse)."""
    if (name, len(args)) not in engine.preds:
        return []
    vs = tuple(Var() if a is None else a for a in args)
    goal = Struct(name, vs) if vs else Atom(name)
    return [tuple(resolve(v) for v in vs) for _ in engine.run(goal)]


def fluent_keys(engine: Engine) -> dict[tuple[str, int], tuple[str, ...]]:
    """fluent(Sig) declarations: (name, arity) -> argument types."""
    out: dict[tuple[str, int], tuple[str, ...]] = {}
    s = Var()
    if ("fluent", 1) not in engine.preds:
        return out
    for _ in engine.run(Struct("fluent", (s,))):
        t = resolve(s)
        if type(t) is Struct:
            out[(t.name, len(t.args))] = tuple(writeq(a) for a in t.args)
        elif type(t) is Atom:
            out[(t.name, 0)] = ()
    return out


def load_operators(engine: Engine) -> list[Operator]:
    """Every tasklevel_operator frame, checked."""
    store = frame_store(engine)
    fluents = fluent_keys(engine)
    ops: list[Operator] = []
    seen: dict[tuple[str, int], str] = {}
    for name in store.names():
        if name == OPERATOR_CLASS or "instance_of" in store.frames[name].slots or \
                OPERATOR_CLASS not in _isa_chain(store, name):
            continue                 # an operation frame (op_1, ...) is an instance, not an operator
        f = store.frames[name]
        for slot in f.slots:
            if slot not in KNOWN_SLOTS:
                raise OperatorError(f"{frame_location(engine, name, slot)}: operator {name}: unknown slot "
                                    f"{slot!r} (known: {', '.join(sorted(KNOWN_SLOTS))})")
        vals = store.inherited_values(name, "op_functionality")
        if not vals:
            raise OperatorError(f"{frame_location(engine, name)}: operator {name}: no op_functionality slot")
        if len(vals) > 1:
            raise OperatorError(f"{frame_location(engine, name, 'op_functionality')}: operator {name}: "
                                f"more than one op_functionality value")
        mapping: dict = {}
        term = copy_term(vals[0][0].term, mapping)
        varnames = {id(mapping[k]): n for k, n in vals[0][0].names.items() if k in mapping}
        parts = to_list(deref(term))
        if parts is None or len(parts) != 5:
            raise OperatorError(
                f"{frame_location(engine, name, 'op_functionality')}: operator {name}: malformed "
                f"op_functionality: expected [Template, Info, Keep, Del, Add], got {writeq(term)}")
        tmpl = deref(parts[0])
        if not _is_callable(tmpl):
            raise OperatorError(f"{frame_location(engine, name, 'op_functionality')}: operator {name}: "
                                f"op_functionality: the template must be a compound term, got {writeq(tmpl)}")
        info, keep, dele, add = (_cond_list(engine, name, w, p) for w, p in
                                 zip(("Info", "Keep", "Del", "Add"), parts[1:]))
        for what, lst in (("Del", dele), ("Add", add)):
            for c in lst:
                c = deref(c)
                k = functor_key(c)
                if fluents and k not in fluents:
                    raise OperatorError(
                        f"{frame_location(engine, name, 'op_functionality')}: operator {name}: {what} "
                        f"list: {writeq(c)} is not a declared fluent (fluent/1)")
        cost_vals = store.inherited_values(name, "op_cost")
        cost = deref(cost_vals[0][0].term) if cost_vals else 1
        if not isinstance(cost, (int, float)) or cost < 0:
            raise OperatorError(f"{frame_location(engine, name, 'op_cost')}: operator {name}: op_cost must be "
                                f"a non-negative number, got {writeq(cost)}")
        exp_vals = store.inherited_values(name, "get_op_expansion")
        expansion = writeq(exp_vals[0][0].term) if exp_vals else None
        cond_vars = set()
        for c in info + keep + dele:
            cond_vars |= {id(v) for v in variables_of(c)}
        fresh = [v for v in variables_of(tmpl) if id(v) not in cond_vars]
        add_vars = {id(v) for c in add for v in variables_of(c)}
        tmpl_vars = {id(v) for v in variables_of(tmpl)}
        stray = [v for c in add for v in variables_of(c) if id(v) not in cond_vars | tmpl_vars]
        if stray:
            raise OperatorError(f"{frame_location(engine, name, 'op_functionality')}: operator {name}: Add "
                                f"list has a variable bound by no condition and not in the template")
        op = Operator(name, tmpl, info, keep, dele, add, cost, expansion,
                      frozenset(id(v) for v in fresh), varnames)
        if op.key in seen:
            raise OperatorError(f"{frame_location(engine, name)}: operator {name}: template "
                                f"{op.key[0]}/{op.key[1]} already defined by {seen[op.key]}")
        seen[op.key] = name
        _ = add_vars
        ops.append(op)
    return ops


def _isa_chain(store: Any, name: str) -> list[str]:
    try:
        return store.ancestors(name, "exclusive")
    except Exception:
        return []


# ---------------------------------------------------------------------------
# the compiled precondition clause
def translate(c: Any) -> Any:
    """A condition as a Prolog goal (kb.conditions)."""
    return to_goal(parse(c))


def order_conditions(op: Operator, term: Any) -> list[Any]:
    """The preconditions of a fresh copy `term` = [T, I, K, D, A], in proof order."""
    parts = to_list(term)
    conds = [deref(c) for c in to_list(parts[2]) + to_list(parts[3]) + to_list(parts[1])]
    # Del and Keep first in the tie-break: they are fluents, cheap and binding.
    occurs: dict[int, int] = {}
    for c in [parts[0]] + conds + to_list(parts[4]):
        for v in variables_of(c):
            occurs[id(v)] = occurs.get(id(v), 0) + 1
    occurs_all: dict[int, int] = {}
    for c in [parts[0]] + conds + to_list(parts[4]):
        count_variables(c, occurs_all)
    var_sets = [{id(v) for v in variables_of(c)} for c in conds]
    inner: list[dict[int, int]] = []
    for c in conds:
        cnt: dict[int, int] = {}
        count_variables(c, cnt)
        inner.append(cnt)
    positives = [i for i, c in enumerate(conds) if is_literal(c)]
    others = [i for i, c in enumerate(conds) if not is_literal(c)]
    bound: set[int] = set()
    out: list[Any] = []

    def place_ready_others() -> None:
        for i in list(others):
            shared = {v for v in var_sets[i] if occurs_all.get(v, 0) > inner[i].get(v, 0)}
            if shared <= bound:
                out.append(conds[i])
                others.remove(i)

    place_ready_others()
    while positives:
        def score(i: int) -> tuple:
            c = conds[i]
            unbound = len({v for v in var_sets[i] if v not in bound and occurs.get(v, 0) > 1})
            first_free = 0
            if type(c) is Struct and c.args:
                a = deref(c.args[0])
                first_free = 1 if type(a) is Var and id(a) not in bound else 0
            return (unbound, first_free, i)
        best = min(positives, key=score)
        positives.remove(best)
        out.append(conds[best])
        bound |= var_sets[best]
        place_ready_others()
    out.extend(conds[i] for i in others)
    return out


def compile_operators(engine: Engine, ops: list[Operator]) -> None:
    """(Re)define '$recall_op'/4 from the operators."""
    key = (OP_PRED, 4)
    p = engine.preds.get(key)
    if p is not None:
        p.clear()
    for op in ops:
        term = op.functionality()
        parts = to_list(term)
        body = conj([translate(c) for c in order_conditions(op, term)])
        head = Struct(OP_PRED, (Atom(op.name), parts[0], parts[3], parts[4]))
        engine.add_clause(Struct(":-", (head, body)), generate=True)
    if p is None and engine.preds.get(key) is None:
        engine.add_clause(Struct(":-", (Struct(OP_PRED, (Var(), Var(), Var(), Var())), Atom("fail"))))
    save_codes()
