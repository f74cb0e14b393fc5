"""Unification, comparison, type tests and term construction (ISO 8.2-8.5)."""
from __future__ import annotations

import functools
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from ..dispatch import LAST
from ..iso_errors import domain_error, instantiation_error, representation_error, type_error
from ..terms import (
    NIL,
    Atom,
    PString,
    Struct,
    Var,
    compare_terms,
    copy_term,
    deref,
    is_acyclic,
    is_ground,
    list_items,
    mklist,
    resolve,
    term_equal,
    to_list,
    variables_of,
)
from .checks import bound, int_arg, list_or_partial, var_or, var_or_nonneg_int
from .registry import Registry

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("terms")

MAX_ARITY = 1_000_000     # as a flag: current_prolog_flag(max_arity, N)

sort_key = functools.cmp_to_key(compare_terms)


# ---------------------------------------------------------------------------
# Unification and comparison.

@BUILTINS.det("=", 2)
def bi_unify(e: Machine, a: tuple) -> bool:
    return e.unify(a[0], a[1])


@BUILTINS.det("\\=", 2)
def bi_not_unifiable(e: Machine, a: tuple) -> bool:
    mark = len(e.trail)
    ok = e.unify(a[0], a[1])
    e.undo_to(mark)
    return not ok


def occurs_in(v: Var, t: Any) -> bool:
    """Whether the unbound variable `v` occurs in `t` (each compound looked
    at once, so a cyclic `t` is walked in finite time)."""
    seen: set[int] = set()
    stack = [t]
    while stack:
        x = deref(stack.pop())
        if x is v:
            return True
        if type(x) is Struct and id(x) not in seen:
            seen.add(id(x))
            stack.extend(x.args)
    return False


def unify_occurs_checked(e: Machine, a: Any, b: Any) -> bool:
    """Unification that never binds a variable to a term containing it, so
    no cyclic term is ever built (ISO 8.2.2)."""
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        x, y = deref(x), deref(y)
        if x is y:
            continue
        if type(x) is Var:
            if occurs_in(x, y):
                return False
            e.bind(x, y)
        elif type(y) is Var:
            if occurs_in(y, x):
                return False
            e.bind(y, x)
        elif type(x) is Struct:
            if type(y) is not Struct or x.name != y.name or len(x.args) != len(y.args):
                return False
            stack.extend(zip(x.args, y.args))
        elif type(x) is not type(y) or type(x) is Atom or x != y:
            return False
    return True


@BUILTINS.det("unify_with_occurs_check", 2)
def bi_unify_with_occurs_check(e: Machine, a: tuple) -> bool:
    mark = len(e.trail)
    if unify_occurs_checked(e, a[0], a[1]):
        return True
    e.undo_to(mark)
    return False


@BUILTINS.det("subsumes_term", 2)
def bi_subsumes_term(e: Machine, a: tuple) -> bool:
    """General subsumes Specific: they unify and Specific's variables stay
    distinct unbound variables."""
    mark = len(e.trail)
    before = mklist(variables_of(a[1]))
    ok = e.unify(a[0], a[1]) and term_equal(before, mklist(variables_of(before)))
    e.undo_to(mark)
    return ok


@BUILTINS.det("==", 2)
def bi_identical(e: Machine, a: tuple) -> bool:
    return term_equal(a[0], a[1])


@BUILTINS.det("\\==", 2)
def bi_not_identical(e: Machine, a: tuple) -> bool:
    return not term_equal(a[0], a[1])


def variant(a: Any, b: Any) -> bool:
    """`a` and `b` are equal up to a one-to-one renaming of their variables (=@=)."""
    left: dict[int, Var] = {}
    right: dict[int, Var] = {}
    seen: set[tuple[int, int]] = set()     # compound pairs met before: terminates on cyclic terms
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        x, y = deref(x), deref(y)
        tx = type(x)
        if tx is Var:
            if type(y) is not Var:
                return False
            if left.setdefault(id(x), y) is not y or right.setdefault(id(y), x) is not x:
                return False
            continue
        if tx is not type(y):
            return False
        if tx is Struct:
            if x.name != y.name or len(x.args) != len(y.args):
                return False
            pair = (id(x), id(y))
            if pair not in seen:
                seen.add(pair)
                stack.extend(zip(x.args, y.args))
        elif x != y and x is not y:
            return False
    return True


@BUILTINS.det("=@=", 2)
def bi_variant(e: Machine, a: tuple) -> bool:
    return variant(a[0], a[1])


@BUILTINS.det("\\=@=", 2)
def bi_not_variant(e: Machine, a: tuple) -> bool:
    return not variant(a[0], a[1])


@BUILTINS.det("@<", 2)
def bi_term_less(e: Machine, a: tuple) -> bool:
    return compare_terms(a[0], a[1]) < 0


@BUILTINS.det("@>", 2)
def bi_term_greater(e: Machine, a: tuple) -> bool:
    return compare_terms(a[0], a[1]) > 0


@BUILTINS.det("@=<", 2)
def bi_term_less_equal(e: Machine, a: tuple) -> bool:
    return compare_terms(a[0], a[1]) <= 0


@BUILTINS.det("@>=", 2)
def bi_term_greater_equal(e: Machine, a: tuple) -> bool:
    return compare_terms(a[0], a[1]) >= 0


@BUILTINS.det("compare", 3)
def bi_compare(e: Machine, a: tuple) -> bool:
    order = var_or(a[0], "atom", (Atom,))
    if type(order) is Atom and order.name not in ("<", ">", "="):
        raise domain_error("order", order)
    c = compare_terms(a[1], a[2])
    return e.unify(order, Atom("<" if c < 0 else ">" if c > 0 else "="))


# ---------------------------------------------------------------------------
# Type tests.

@BUILTINS.det("var", 1)
def bi_var(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is Var


@BUILTINS.det("nonvar", 1)
def bi_nonvar(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is not Var


@BUILTINS.det("atom", 1)
def bi_atom(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is Atom


@BUILTINS.det("number", 1)
def bi_number(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) in (int, float)


@BUILTINS.det("integer", 1)
def bi_integer(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is int


@BUILTINS.det("float", 1)
def bi_float(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is float


@BUILTINS.det("atomic", 1)
def bi_atomic(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) in (Atom, int, float, PString)


@BUILTINS.det("compound", 1)
def bi_compound(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is Struct


@BUILTINS.det("callable", 1)
def bi_callable(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) in (Atom, Struct)


@BUILTINS.det("is_list", 1)
def bi_is_list(e: Machine, a: tuple) -> bool:
    return to_list(a[0]) is not None


@BUILTINS.det("string", 1)
def bi_string(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is PString


@BUILTINS.det("ground", 1)
def bi_ground(e: Machine, a: tuple) -> bool:
    return is_ground(a[0])


@BUILTINS.det("is_dict", 1)
def bi_is_dict(e: Machine, a: tuple) -> bool:
    return False


@BUILTINS.det("acyclic_term", 1)
def bi_acyclic_term(e: Machine, a: tuple) -> bool:
    return is_acyclic(a[0])


@BUILTINS.det("cyclic_term", 1)
def bi_cyclic_term(e: Machine, a: tuple) -> bool:
    return not is_acyclic(a[0])


@BUILTINS.det("blob", 2)
def bi_blob(e: Machine, a: tuple) -> bool:
    return type(deref(a[0])) is Atom and e.unify(a[1], Atom("text"))


# ---------------------------------------------------------------------------
# Term construction and inspection.

@BUILTINS.det("functor", 3)
def bi_functor(e: Machine, a: tuple) -> bool:
    t = deref(a[0])
    if type(t) is Struct:
        return e.unify(a[1], Atom(t.name)) and e.unify(a[2], len(t.args))
    if type(t) is not Var:
        return e.unify(a[1], t) and e.unify(a[2], 0)
    name, n = deref(a[1]), deref(a[2])
    if type(name) is Var or type(n) is Var:
        raise instantiation_error()
    if type(n) is not int:
        raise type_error("integer", n)
    if n < 0:
        raise domain_error("not_less_than_zero", n)
    if type(name) is Struct:
        raise type_error("atomic", name)
    if n == 0:
        return e.unify(t, name)
    if type(name) is not Atom:
        raise type_error("atom", name)
    if n > MAX_ARITY:
        raise representation_error("max_arity")
    return e.unify(t, Struct(name.name, tuple(Var() for _ in range(n))))


@BUILTINS.nondet("arg", 3)
def bi_arg(e: Machine, a: tuple) -> Iterator[bool]:
    n = var_or(a[0], "integer", (int,))
    t = bound(a[1])
    if type(t) is not Struct:
        raise type_error("compound", t)
    if type(n) is int:
        if n < 0:
            raise domain_error("not_less_than_zero", n)
        if 1 <= n <= len(t.args) and e.unify(a[2], t.args[n - 1]):
            yield LAST
        return
    for i, arg in enumerate(t.args, 1):
        mark = len(e.trail)
        if e.unify(n, i) and e.unify(a[2], arg):
            yield True
        e.undo_to(mark)


@BUILTINS.det("=..", 2)
def bi_univ(e: Machine, a: tuple) -> bool:
    t = deref(a[0])
    if type(t) is Struct:
        return e.unify(a[1], mklist([Atom(t.name), *t.args]))
    if type(t) is not Var:
        return e.unify(a[1], mklist([t]))
    items, tail = list_items(a[1])
    if type(tail) is Var:
        raise instantiation_error()
    if tail is not NIL:
        raise type_error("list", deref(a[1]))
    if not items:
        raise domain_error("non_empty_list", NIL)
    head = deref(items[0])
    if type(head) is Var:
        raise instantiation_error()
    if len(items) == 1:
        if type(head) is Struct:
            raise type_error("atomic", head)
        return e.unify(t, head)
    if type(head) is not Atom:
        raise type_error("atom", head)
    if len(items) - 1 > MAX_ARITY:
        raise representation_error("max_arity")
    return e.unify(t, Struct(head.name, tuple(items[1:])))


@BUILTINS.det("copy_term", 2)
def bi_copy_term(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], copy_term(a[0]))


@BUILTINS.det("term_variables", 2)
def bi_term_variables(e: Machine, a: tuple) -> bool:
    list_or_partial(a[1])
    return e.unify(a[1], mklist(variables_of(a[0])))


@BUILTINS.det("setarg", 3)
def bi_setarg(e: Machine, a: tuple) -> bool:
    n, t = int_arg(a[0]), bound(a[1])
    if type(t) is not Struct:
        raise type_error("compound", t)
    if not 1 <= n <= len(t.args):
        return False
    old = t.args
    t.args = old[:n - 1] + (deref(a[2]),) + old[n:]
    e.trail.append(lambda: setattr(t, "args", old))
    return True


@BUILTINS.det("nb_setarg", 3)
def bi_nb_setarg(e: Machine, a: tuple) -> bool:
    n, t = int_arg(a[0]), bound(a[1])
    if type(t) is not Struct:
        raise type_error("compound", t)
    if not 1 <= n <= len(t.args):
        return False
    t.args = t.args[:n - 1] + (resolve(a[2]),) + t.args[n:]
    return True


@BUILTINS.det("numbervars", 3)
def bi_numbervars(e: Machine, a: tuple) -> bool:
    n = int_arg(a[1])
    var_or_nonneg_int(a[2])
    for v in variables_of(a[0]):
        e.bind(v, Struct("$VAR", (n,)))
        n += 1
    return e.unify(a[2], n)
