"""Arithmetic evaluation and comparison (ISO 8.6, 8.7) and the integer
relations succ/2, plus/3, between/3."""
from __future__ import annotations

import math
from collections.abc import Iterator
from typing import TYPE_CHECKING

from .. import arith
from ..dispatch import LAST
from ..iso_errors import instantiation_error, type_error
from ..terms import Atom, Var, deref
from .checks import int_arg, var_or, var_or_nonneg_int
from .registry import Registry

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("arith")


@BUILTINS.det("is", 2)
def bi_is(e: Machine, a: tuple) -> bool:
    return e.unify(a[0], arith.evaluate(a[1]))


@BUILTINS.det("=:=", 2)
def bi_arith_equal(e: Machine, a: tuple) -> bool:
    return arith.compare_numbers(a[0], a[1]) == 0


@BUILTINS.det("=\\=", 2)
def bi_arith_not_equal(e: Machine, a: tuple) -> bool:
    return arith.compare_numbers(a[0], a[1]) != 0


@BUILTINS.det("<", 2)
def bi_arith_less(e: Machine, a: tuple) -> bool:
    return arith.compare_numbers(a[0], a[1]) < 0


@BUILTINS.det(">", 2)
def bi_arith_greater(e: Machine, a: tuple) -> bool:
    return arith.compare_numbers(a[0], a[1]) > 0


@BUILTINS.det("=<", 2)
def bi_arith_less_equal(e: Machine, a: tuple) -> bool:
    return arith.compare_numbers(a[0], a[1]) <= 0


@BUILTINS.det(">=", 2)
def bi_arith_greater_equal(e: Machine, a: tuple) -> bool:
    return arith.compare_numbers(a[0], a[1]) >= 0


@BUILTINS.det("succ", 2)
def bi_succ(e: Machine, a: tuple) -> bool:
    x = var_or_nonneg_int(a[0])
    y = var_or_nonneg_int(a[1])
    if type(x) is int:
        return e.unify(y, x + 1)
    if type(y) is int:
        return y > 0 and e.unify(x, y - 1)
    raise instantiation_error()


@BUILTINS.det("plus", 3)
def bi_plus(e: Machine, a: tuple) -> bool:
    x, y, z = (var_or(t, "integer", (int,)) for t in a)
    if type(x) is int and type(y) is int:
        return e.unify(z, x + y)
    if type(x) is int and type(z) is int:
        return e.unify(y, z - x)
    if type(y) is int and type(z) is int:
        return e.unify(x, z - y)
    raise instantiation_error()


@BUILTINS.nondet("between", 3)
def bi_between(e: Machine, a: tuple) -> Iterator[bool]:
    lo = int_arg(a[0])
    hi_t = deref(a[1])
    if type(hi_t) is Atom and hi_t.name in ("inf", "infinite"):
        hi: float = math.inf
    else:
        hi = int_arg(hi_t)
    x = deref(a[2])
    if type(x) is int:
        if lo <= x <= hi:
            yield LAST
        return
    if type(x) is not Var:
        raise type_error("integer", x)
    i = lo
    while i <= hi:
        x.ref = i
        e.trail.append(x)
        yield LAST if i == hi else True
        i += 1
