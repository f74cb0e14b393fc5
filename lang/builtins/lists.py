"""List builtins: length/2, the sorts (ISO 8.4.3, 8.4.4 of Cor.2), and the
arithmetic and set helpers of SWI-Prolog's library(lists)."""
from __future__ import annotations

import functools
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from .. import arith
from ..dispatch import LAST
from ..iso_errors import domain_error, instantiation_error, type_error
from ..memory import reserve_cells
from ..terms import NIL, Struct, Var, deref, list_items, mklist, term_equal
from .checks import atom_arg, int_arg, list_or_partial, proper_list, var_or
from .registry import Registry
from .terms import compare_terms, sort_key

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("lists")


@BUILTINS.nondet("length", 2)
def bi_length(e: Machine, a: tuple) -> Iterator[bool]:
    items, tail = list_items(a[0])
    n = var_or(a[1], "integer", (int,))
    if tail is NIL:
        if e.unify(n, len(items)):
            yield LAST
        return
    if type(tail) is not Var:
        raise type_error("list", deref(a[0]))
    if type(n) is int:
        if n < 0:
            raise domain_error("not_less_than_zero", n)
        reserve_cells(n - len(items))
        if n >= len(items) and e.unify(tail, mklist([Var() for _ in range(n - len(items))])):
            yield LAST
        return
    if n is tail:
        raise domain_error("non_cyclic", deref(a[0]))     # length(L, L)
    k = len(items)
    while True:
        mark = len(e.trail)
        if e.unify(tail, mklist([Var() for _ in range(k - len(items))])) and e.unify(n, k):
            yield True
        e.undo_to(mark)
        k += 1


@BUILTINS.det("msort", 2)
def bi_msort(e: Machine, a: tuple) -> bool:
    items = proper_list(a[0])
    list_or_partial(a[1])
    return e.unify(a[1], mklist(sorted(items, key=sort_key)))


def dedup(items: list[Any]) -> list[Any]:
    """Drop each element equal (in the standard order) to the one before."""
    out: list[Any] = []
    for t in items:
        if not out or compare_terms(out[-1], t) != 0:
            out.append(t)
    return out


@BUILTINS.det("sort", 2)
def bi_sort(e: Machine, a: tuple) -> bool:
    items = proper_list(a[0])
    list_or_partial(a[1])
    return e.unify(a[1], mklist(dedup(sorted(items, key=sort_key))))


@BUILTINS.det("sort", 4)
def bi_sort4(e: Machine, a: tuple) -> bool:
    key = int_arg(a[0])
    if key < 0:
        raise domain_error("not_less_than_zero", key)
    order = atom_arg(a[1]).name
    if order not in ("@<", "@>", "@=<", "@>="):
        raise domain_error("order", deref(a[1]))
    items = proper_list(a[2])
    list_or_partial(a[3])

    def pick(t: Any) -> Any:
        if key == 0:
            return t
        t = deref(t)
        if type(t) is Var:
            raise instantiation_error()
        if type(t) is not Struct:
            raise type_error("compound", t)
        if len(t.args) < key:
            raise type_error("compound", t)
        return t.args[key - 1]
    for t in items:
        pick(t)
    keyed = functools.cmp_to_key(lambda x, y: compare_terms(pick(x), pick(y)))
    out = sorted(items, key=keyed, reverse=order in ("@>", "@>="))
    if order in ("@<", "@>"):
        unique: list[Any] = []
        for t in out:
            if not unique or compare_terms(pick(unique[-1]), pick(t)) != 0:
                unique.append(t)
        out = unique
    return e.unify(a[3], mklist(out))


@BUILTINS.det("keysort", 2)
def bi_keysort(e: Machine, a: tuple) -> bool:
    items = proper_list(a[0])
    for t in items:
        t = deref(t)
        if type(t) is Var:
            raise instantiation_error()
        if not (type(t) is Struct and t.name == "-" and len(t.args) == 2):
            raise type_error("pair", t)
    out_items, out_tail = list_or_partial(a[1])
    for t in out_items:
        t = deref(t)
        if type(t) is not Var and not (type(t) is Struct and t.name == "-" and len(t.args) == 2):
            raise type_error("pair", t)
    return e.unify(a[1], mklist(sorted(items, key=lambda t: sort_key(deref(t).args[0]))))


@BUILTINS.det("sum_list", 2)
def bi_sum_list(e: Machine, a: tuple) -> bool:
    total: Any = 0
    for x in proper_list(a[0]):
        total = arith.BINARY["+"](total, arith.evaluate(x))
    return e.unify(a[1], total)


BUILTINS.alias("sumlist", 2, ("sum_list", 2))


def _extreme(e: Machine, a: tuple, pick_max: bool) -> bool:
    items = proper_list(a[0])
    if not items:
        return False
    best = arith.evaluate(items[0])
    for x in items[1:]:
        v = arith.evaluate(x)
        if (v > best) if pick_max else (v < best):
            best = v
    return e.unify(a[1], best)


@BUILTINS.det("max_list", 2)
def bi_max_list(e: Machine, a: tuple) -> bool:
    return _extreme(e, a, True)


@BUILTINS.det("min_list", 2)
def bi_min_list(e: Machine, a: tuple) -> bool:
    return _extreme(e, a, False)


@BUILTINS.det("numlist", 3)
def bi_numlist(e: Machine, a: tuple) -> bool:
    lo, hi = int_arg(a[0]), int_arg(a[1])
    if lo > hi:
        return False
    reserve_cells(hi - lo)
    return e.unify(a[2], mklist(range(lo, hi + 1)))


@BUILTINS.det("memberchk", 2)
def bi_memberchk(e: Machine, a: tuple) -> bool:
    items, t = list_items(a[1])
    for x in items:
        mark = len(e.trail)
        if e.unify(a[0], x):
            return True
        e.undo_to(mark)
    if type(t) is Var:
        return e.unify(t, Struct(".", (a[0], Var())))
    if type(t) is Struct:          # a cyclic list
        raise type_error("list", a[1])
    return False


@BUILTINS.det("list_to_set", 2)
def bi_list_to_set(e: Machine, a: tuple) -> bool:
    out: list[Any] = []
    for x in proper_list(a[0]):
        if not any(term_equal(x, y) for y in out):
            out.append(x)
    return e.unify(a[1], mklist(out))

