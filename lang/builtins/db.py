"""The clause database (ISO 8.8, 8.9): assert, retract, abolish, clause/2,
current_predicate/1, declarations and predicate properties.

A predicate is *static* when it is a builtin, a library predicate, or was
consulted and not declared dynamic; modifying one is
permission_error(modify, static_procedure, Name/Arity), as in ISO and SWI."""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from ..compile import _Frame, decompile
from ..database import Pred
from ..dispatch import K_USER, LAST
from ..iso_errors import domain_error, indicator, permission_error, representation_error, type_error
from ..tabling import HIDDEN, MODES, abolish_all, declare, is_tabled
from ..terms import TRUE, Atom, Struct, Var, deref, functor_key, to_list
from .checks import bound, callable_arg, clause_parts, pred_indicator, pred_key, var_or
from .registry import Registry
from .terms import MAX_ARITY

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("db")


def _entry(e: Machine, key: tuple[str, int]) -> Any:
    """The dispatch entry of `key`, a tabled predicate's as the user
    predicate it is (its calls go through lang.tabling)."""
    entry = e.table.get(key)
    if entry is not None and entry[0] != K_USER and is_tabled(e, key):
        return [K_USER, e.preds[key]]
    return entry


def is_static(e: Machine, key: tuple[str, int]) -> bool:
    entry = _entry(e, key)
    if entry is None:
        return False
    if entry[0] != K_USER:
        return True
    p = entry[1]
    return not p.dynamic and (p.defined or key in e.library_keys)


def _modifiable(e: Machine, key: tuple[str, int]) -> Pred:
    """The dynamic predicate `key` (created dynamic when new), or a
    permission_error for a static one."""
    if is_static(e, key):
        raise permission_error("modify", "static_procedure", indicator(*key))
    p = e.pred(key)
    p.dynamic = True
    return p


def _assert(e: Machine, a: tuple, at_end: bool) -> bool:
    head, _ = clause_parts(a[0])
    _modifiable(e, functor_key(head))
    e.add_clause(deref(a[0]), at_end)
    return True


@BUILTINS.det("assertz", 1)
def bi_assertz(e: Machine, a: tuple) -> bool:
    return _assert(e, a, True)


BUILTINS.alias("assert", 1, ("assertz", 1))


@BUILTINS.det("asserta", 1)
def bi_asserta(e: Machine, a: tuple) -> bool:
    return _assert(e, a, False)


def body_term(clause: Any, frame: list) -> Any:
    """A clause's body as a term (`true` for a fact), sharing `frame` with its head."""
    if not clause.body:
        return TRUE
    goals = [decompile(g, frame) for g in clause.body]
    body = goals[-1]
    for g in reversed(goals[:-1]):
        body = Struct(",", (g, body))
    return body


def _head_and_body(term: Any) -> tuple[Any, Any]:
    term = bound(term)
    if type(term) is Struct and term.name == ":-" and len(term.args) == 2:
        return bound(term.args[0]), deref(term.args[1])
    return term, TRUE


@BUILTINS.nondet("retract", 1)
def bi_retract(e: Machine, a: tuple) -> Iterator[bool]:
    head, body = _head_and_body(a[0])
    if type(head) not in (Atom, Struct):
        raise type_error("callable", head)
    key = functor_key(head)
    if is_static(e, key):
        raise permission_error("modify", "static_procedure", indicator(*key))
    p = e.preds.get(key)
    if p is None:
        return
    first = deref(head.args[0]) if type(head) is Struct and head.args else None
    for clause, last in _matches(e, p.candidates(first), head, body):
        p.remove(clause)
        yield LAST if last else True


def _matches(e: Machine, clauses: list, head: Any, body: Any) -> Iterator[tuple[Any, bool]]:
    """Each live clause that unifies with `head :- body`, its bindings in
    place, and whether no later clause does (so the last answer leaves no
    choicepoint, as SWI-Prolog's clause/2 and retract/1)."""
    live = list(clauses)

    def match(clause: Any) -> bool:
        frame = _Frame()
        return e.unify(head, decompile(clause.head, frame)) and e.unify(body, body_term(clause, frame))

    def next_match(start: int) -> int | None:
        for j in range(start, len(live)):
            if live[j].erased:
                continue
            mark = len(e.trail)
            ok = match(live[j])
            e.undo_to(mark)
            if ok:
                return j
        return None

    i = next_match(0)
    while i is not None:
        if live[i].erased:          # removed by the computation since it was found
            i = next_match(i + 1)
            continue
        j = next_match(i + 1)
        mark = len(e.trail)
        if match(live[i]):
            yield live[i], j is None
        e.undo_to(mark)
        i = j


@BUILTINS.det("retractall", 1)
def bi_retractall(e: Machine, a: tuple) -> bool:
    head = callable_arg(a[0])
    p = _modifiable(e, functor_key(head))
    for clause in list(p.clauses):
        mark = len(e.trail)
        if e.unify(head, decompile(clause.head)):
            p.remove(clause)
        e.undo_to(mark)
    return True


@BUILTINS.det("abolish", 1)
def bi_abolish(e: Machine, a: tuple) -> bool:
    key = pred_key(a[0])
    if key[1] > MAX_ARITY:
        raise representation_error("max_arity")
    if is_static(e, key):
        raise permission_error("modify", "static_procedure", indicator(*key))
    p = e.preds.get(key)
    if p is not None:
        p.clear()
        p.dynamic = False
        p.defined = False
    return True


def _clause_pred(e: Machine, head: Any) -> Pred | None:
    head = callable_arg(head)
    key = functor_key(head)
    entry = _entry(e, key)
    if entry is not None and entry[0] != K_USER:
        raise permission_error("access", "private_procedure", indicator(*key))
    return e.preds.get(key)


@BUILTINS.nondet("clause", 2)
def bi_clause(e: Machine, a: tuple) -> Iterator[bool]:
    head = deref(a[0])
    p = _clause_pred(e, head)
    var_or(a[1], "callable", (Atom, Struct))
    if p is None:
        return
    for _, last in _matches(e, p.clauses, head, a[1]):
        yield LAST if last else True


def _spec_list(t: Any) -> list[Any]:
    """`dynamic(a/1, b/2)`, `dynamic([a/1, b/2])` or `dynamic((a/1, b/2))`."""
    t = bound(t)
    items = to_list(t)
    if items is not None:
        return items
    out = []
    seen: set[int] = set()
    while type(t) is Struct and t.name == "," and len(t.args) == 2:
        if id(t) in seen:       # a cyclic conjunction (X = (a/1, X)): no end to declare
            raise type_error("predicate_indicator", t)
        seen.add(id(t))
        out.append(t.args[0])
        t = bound(t.args[1])
    out.append(t)
    return out


def _declare(e: Machine, a: tuple, attr: str) -> bool:
    for spec in _spec_list(a[0]):
        key = pred_key(spec)
        entry = _entry(e, key)
        if entry is not None and entry[0] != K_USER:
            raise permission_error("modify", "static_procedure", indicator(*key))
        p = e.preds[key] if is_tabled(e, key) else e.pred(key)
        setattr(p, attr, True)
        if attr == "dynamic":
            p.defined = True
    return True


@BUILTINS.det("dynamic", 1)
def bi_dynamic(e: Machine, a: tuple) -> bool:
    return _declare(e, a, "dynamic")


@BUILTINS.det("table", 1)
def bi_table(e: Machine, a: tuple) -> bool:
    """`:- table p/2, q/1.`, each maybe `as Mode` (lang.tabling)."""
    for spec in _spec_list(a[0]):
        spec, mode = deref(spec), "auto"
        if type(spec) is Struct and spec.name == "as" and len(spec.args) == 2:
            mode_t = deref(spec.args[1])
            if not (type(mode_t) is Atom and mode_t.name in MODES):
                raise domain_error("tabled_mode", mode_t)
            spec, mode = deref(spec.args[0]), mode_t.name
        declare(e, pred_key(spec), mode)
    return True


@BUILTINS.det("abolish_all_tables", 0)
def bi_abolish_all_tables(e: Machine, a: tuple) -> bool:
    abolish_all(e)
    return True


@BUILTINS.det("discontiguous", 1)
def bi_discontiguous(e: Machine, a: tuple) -> bool:
    return _declare(e, a, "discontiguous")


@BUILTINS.det("multifile", 1)
def bi_multifile(e: Machine, a: tuple) -> bool:
    return _declare(e, a, "multifile")


@BUILTINS.nondet("current_predicate", 1)
def bi_current_predicate(e: Machine, a: tuple) -> Iterator[bool]:
    spec = deref(a[0])
    if type(spec) is Struct and spec.name == ":" and len(spec.args) == 2:
        spec = deref(spec.args[1])
    name, arity = pred_indicator(spec, allow_vars=True)
    if type(name) is Atom and type(arity) is int:
        p = e.preds.get((name.name, arity))
        if p is not None and (p.clauses or p.dynamic) and (name.name, arity) not in e.library_keys:
            yield LAST
        return
    for key, p in sorted(e.preds.items()):
        if not (p.clauses or p.dynamic) or key in e.library_keys:
            continue
        mark = len(e.trail)
        if e.unify(spec, indicator(*key)):
            yield True
        e.undo_to(mark)


@BUILTINS.nondet("predicate_property", 2)
def bi_predicate_property(e: Machine, a: tuple) -> Iterator[bool]:
    head = deref(a[0])
    if type(head) is Struct and head.name == ":" and len(head.args) == 2:
        head = deref(head.args[1])
    if type(head) is Var:
        heads = [(key, entry) for key, entry in sorted(e.table.items())]
    elif type(head) in (Atom, Struct):
        entry = e.table.get(functor_key(head))
        heads = [(functor_key(head), entry)] if entry is not None else []
    else:
        raise type_error("callable", head)
    for key, entry in heads:
        for prop in _properties(e, key, entry):
            mark = len(e.trail)
            template = Struct(key[0], tuple(Var() for _ in range(key[1]))) if key[1] else Atom(key[0])
            if e.unify(head, template) and e.unify(a[1], prop):
                yield True
            e.undo_to(mark)


def _properties(e: Machine, key: tuple[str, int], entry: Any) -> list[Any]:
    if key[0].startswith(HIDDEN):
        return []
    tabled = is_tabled(e, key)
    entry = _entry(e, key)
    if entry[0] != K_USER:
        return [Atom("built_in"), Atom("defined"), Atom("static")]
    p = entry[1]
    if not (p.defined or p.clauses or p.dynamic or tabled):
        return []
    props: list[Any] = [Atom("defined"), Atom("dynamic" if p.dynamic else "static"),
                        Struct("number_of_clauses", (len(p.clauses),))]
    if key in e.library_keys:
        props.append(Atom("library"))
    if p.discontiguous:
        props.append(Atom("discontiguous"))
    if p.multifile:
        props.append(Atom("multifile"))
    if tabled:
        props.append(Atom("tabled"))
    return props

