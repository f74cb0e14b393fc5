"""Arithmetic evaluation with SWI-Prolog 9's default flags: unbounded
integers, `/` giving an integer when the division is exact, `//` and `rem`
truncating toward zero, `**` on integers staying integer for non-negative
exponents, and float overflow or division by zero as evaluation errors."""
from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

from .errors import PrologError
from .iso_errors import domain_error, evaluation_error, instantiation_error, type_error
from .memory import reserve_bits
from .terms import NIL, Atom, PString, Struct, Var, deref


def _need_int(x: Any, op: str) -> int:
    if type(x) is not int:
        raise type_error("integer", x)
    return x


def _check_float(x: float) -> float:
    if math.isinf(x):
        raise evaluation_error("float_overflow")
    if math.isnan(x):
        raise evaluation_error("undefined")
    return x


def _div(a: Any, b: Any) -> Any:
    if type(a) is int and type(b) is int:
        if b == 0:
            raise evaluation_error("zero_divisor")
        if a % b == 0:
            return a // b
        return _check_float(a / b)
    if b == 0:
        raise evaluation_error("undefined" if a == 0 else "zero_divisor")
    return _check_float(a / b)


def _intdiv(a: Any, b: Any) -> int:
    a, b = _need_int(a, "//"), _need_int(b, "//")
    if b == 0:
        raise evaluation_error("zero_divisor")
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b >= 0) else -q


def _rem(a: Any, b: Any) -> int:
    a, b = _need_int(a, "rem"), _need_int(b, "rem")
    if b == 0:
        raise evaluation_error("zero_divisor")
    return a - b * _intdiv(a, b)


def _mod(a: Any, b: Any) -> int:
    a, b = _need_int(a, "mod"), _need_int(b, "mod")
    if b == 0:
        raise evaluation_error("zero_divisor")
    return a % b


def _floordiv(a: Any, b: Any) -> int:
    a, b = _need_int(a, "div"), _need_int(b, "div")
    if b == 0:
        raise evaluation_error("zero_divisor")
    return a // b


# CPython raises big integers to big powers in about n^1.6 time: 7^(10^7)
# (28 million bits) takes 5 s, 7^(10^8) minutes. A power of a base that is
# not a power of two is refused past this size, with a resource error, where
# GMP-based systems answer at once; powers of two are shifts and stay fast.
POWER_BITS_LIMIT = 1 << 25


def _int_power(a: int, b: int) -> int:
    bits = b * (a.bit_length() - 1)
    reserve_bits(bits)
    if bits > POWER_BITS_LIMIT and abs(a) & (abs(a) - 1):
        raise PrologError(Struct("error", (Struct("resource_error", (Atom("integer_size"),)), Var())))
    return a ** b


def _power(a: Any, b: Any) -> Any:
    """`**`: integer for integer arguments with a non-negative exponent."""
    if type(a) is int and type(b) is int:
        if b >= 0:
            return _int_power(a, b)
        if a in (1, -1):
            return 1 if a == 1 or b % 2 == 0 else -1
        if a == 0:
            raise evaluation_error("zero_divisor")
        return _check_float(float(a) ** b)
    return _fpow(a, b)


def _caret(a: Any, b: Any) -> Any:
    """`^`: integer power; a negative exponent is an error unless the base is ±1."""
    if type(a) is int and type(b) is int:
        if b >= 0:
            return _int_power(a, b)
        if a == 1:
            return 1
        if a == -1:
            return 1 if b % 2 == 0 else -1
        if a == 0:
            raise evaluation_error("zero_divisor")
        raise type_error("float", a)
    return _fpow(a, b)


def _fpow(a: Any, b: Any) -> float:
    try:
        r = float(a) ** float(b)
    except OverflowError:
        raise evaluation_error("float_overflow") from None
    except ZeroDivisionError:
        raise evaluation_error("zero_divisor") from None
    if isinstance(r, complex):
        raise evaluation_error("undefined")
    return _check_float(r)


def _round(x: Any) -> int:
    if type(x) is int:
        return x
    _finite(x)
    return int(math.floor(x + 0.5)) if x >= 0 else -int(math.floor(-x + 0.5))


def _finite(x: float) -> None:
    if math.isinf(x) or math.isnan(x):
        raise evaluation_error("undefined")


def _to_int(fn: Callable[[float], Any]) -> Callable[[Any], int]:
    def op(x: Any) -> int:
        if type(x) is int:
            return x
        _finite(x)
        return int(fn(x))
    return op


def _float_fn(fn: Callable[..., float], check_domain: Callable[..., bool] | None = None) -> Callable[..., float]:
    def op(*xs: Any) -> float:
        if check_domain is not None and not check_domain(*xs):
            raise evaluation_error("undefined")
        try:
            return _check_float(fn(*map(float, xs)))
        except OverflowError:
            raise evaluation_error("float_overflow") from None
        except ValueError:
            raise evaluation_error("undefined") from None
    return op


def _sign(x: Any) -> Any:
    if type(x) is int:
        return (x > 0) - (x < 0)
    return math.copysign(1.0, x) if x != 0 else 0.0


def _minmax(pick: Callable[[Any, Any], bool]) -> Callable[[Any, Any], Any]:
    def op(a: Any, b: Any) -> Any:
        if a == b and type(a) is not type(b):
            return a if type(a) is float else b      # 1 and 1.0: the float, as SWI-Prolog
        return a if pick(a, b) else b
    return op


def _shift(a: Any, b: Any, left: bool) -> int:
    """`<<` and `>>`; a negative count shifts the other way (as SWI-Prolog)."""
    a, b = _need_int(a, "<<"), _need_int(b, "<<")
    if not left:
        b = -b
    if b < 0:
        return a >> min(-b, a.bit_length() + 1)
    if a:
        reserve_bits(b)
    return a << b


def _log2(x: Any) -> float:
    if x <= 0:
        raise evaluation_error("undefined")
    return math.log2(x)


def _log(x: Any, base: Any = None) -> float:
    if base is None:
        if x <= 0:
            raise evaluation_error("undefined")
        return math.log(x)
    if x <= 0 or base <= 0:
        raise evaluation_error("undefined")
    return math.log(x) / math.log(base)


def _integer(x: Any) -> int:
    return _round(x)


def _float(x: Any) -> float:
    try:
        return float(x)
    except OverflowError:
        raise evaluation_error("float_overflow") from None


def _random_float() -> float:
    import random  # here, not at every start
    return random.random()


def _random_int(n: Any) -> int:
    n = _need_int(n, "random")
    if n < 1:
        raise domain_error("not_less_than_one", n)
    import random  # here, not at every start
    return random.randrange(n)


def _msb(x: Any) -> int:
    return _need_int(x, "msb").bit_length() - 1


def _popcount(a: Any) -> int:
    a = _need_int(a, "popcount")
    if a < 0:
        raise type_error("not_less_than_zero", a)
    return bin(a).count("1")


def _gcd(a: Any, b: Any) -> int:
    return math.gcd(_need_int(a, "gcd"), _need_int(b, "gcd"))


def _cot(x: float) -> float:
    t = math.tan(x)
    if t == 0:
        raise ValueError("cot of a multiple of pi")
    return 1.0 / t


BINARY: dict[str, Callable[[Any, Any], Any]] = {
    "+": lambda a, b: _check_float(a + b) if type(a) is float or type(b) is float else a + b,
    "-": lambda a, b: _check_float(a - b) if type(a) is float or type(b) is float else a - b,
    "*": lambda a, b: _check_float(a * b) if type(a) is float or type(b) is float else a * b,
    "/": _div, "//": _intdiv, "rem": _rem, "mod": _mod, "div": _floordiv,
    "**": _power, "^": _caret,
    "min": _minmax(lambda a, b: a <= b), "max": _minmax(lambda a, b: a >= b),
    ">>": lambda a, b: _shift(a, b, False), "<<": lambda a, b: _shift(a, b, True),
    "/\\": lambda a, b: _need_int(a, "/\\") & _need_int(b, "/\\"),
    "\\/": lambda a, b: _need_int(a, "\\/") | _need_int(b, "\\/"),
    "xor": lambda a, b: _need_int(a, "xor") ^ _need_int(b, "xor"),
    "atan2": _float_fn(math.atan2), "atan": _float_fn(math.atan2),
    "copysign": _float_fn(math.copysign),
    "log": lambda base, x: _check_float(_log(x, base)),
    "gcd": _gcd,
}

UNARY: dict[str, Callable[[Any], Any]] = {
    "-": lambda a: -a, "+": lambda a: a,
    "abs": abs, "sign": _sign,
    "sqrt": _float_fn(math.sqrt, lambda x: x >= 0),
    "sin": _float_fn(math.sin), "cos": _float_fn(math.cos), "tan": _float_fn(math.tan),
    "asin": _float_fn(math.asin), "acos": _float_fn(math.acos), "atan": _float_fn(math.atan),
    "sinh": _float_fn(math.sinh), "cosh": _float_fn(math.cosh), "tanh": _float_fn(math.tanh),
    "asinh": _float_fn(math.asinh), "acosh": _float_fn(math.acosh), "atanh": _float_fn(math.atanh),
    "cot": _float_fn(_cot),
    "exp": _float_fn(math.exp), "log": _log, "log2": _log2,
    "float": _float, "integer": _integer,
    "float_integer_part": lambda x: float(math.trunc(x)) if type(x) is float else float(x),
    "float_fractional_part": lambda x: x - math.trunc(x) if type(x) is float else 0,
    "truncate": _to_int(math.trunc), "round": _round,
    "ceiling": _to_int(math.ceil), "floor": _to_int(math.floor),
    "\\": lambda a: ~_need_int(a, "\\"),
    "msb": _msb, "succ": lambda a: _need_int(a, "succ") + 1,
    "popcount": _popcount,
    "random": _random_int,
}

CONSTANTS: dict[str, Callable[[], Any]] = {
    "pi": lambda: math.pi, "e": lambda: math.e, "inf": lambda: math.inf,
    "infinite": lambda: math.inf, "nan": lambda: math.nan, "epsilon": lambda: 2.220446049250313e-16,
    "max_tagged_integer": lambda: (1 << 60) - 1, "min_tagged_integer": lambda: -(1 << 60),
    "random": lambda: _random_float(), "random_float": lambda: _random_float(),
    "cputime": lambda: time.process_time(), "realtime": lambda: int(time.time()),
    "max_integer": lambda: 9223372036854775807, "min_integer": lambda: -9223372036854775808,
}


def evaluate(term: Any) -> Any:
    """Evaluate an arithmetic expression. Recursion is on the expression's
    depth, which for real programs is small and fastest so; an expression too
    deep for the Python stack is evaluated again with an explicit one."""
    try:
        return _evaluate(term)
    except RecursionError:
        return _evaluate_deep(term)


def _evaluate_deep(term: Any) -> Any:
    """Post-order evaluation on explicit stacks: the same left-to-right order,
    hence the same first error, as the recursive evaluation."""
    values: list[Any] = []
    work: list[tuple[bool, Any]] = [(False, term)]
    while work:
        apply, item = work.pop()
        if apply:
            fn, arity = item
            if arity == 2:
                b = values.pop()
                values.append(fn(values.pop(), b))
            else:
                values.append(fn(values.pop()))
            continue
        x = deref(item)
        if type(x) is Struct:
            args = x.args
            fn = BINARY.get(x.name) if len(args) == 2 else UNARY.get(x.name) if len(args) == 1 else None
            if fn is not None:
                work.append((True, (fn, len(args))))
                work.extend((False, arg) for arg in reversed(args))
                continue
            if x.name == "." and len(args) == 2 and deref(args[1]) is NIL:
                head = deref(args[0])
                if not (type(head) is Atom and len(head.name) == 1):
                    work.append((False, head))
                    continue
        values.append(_evaluate(x))
    return values[0]


def _evaluate(term: Any) -> Any:
    term = deref(term)
    t = type(term)
    if t is int or t is float:
        return term
    if t is Var:
        raise instantiation_error()
    if t is Struct:
        args = term.args
        if len(args) == 2:
            fn = BINARY.get(term.name)
            if fn is not None:
                return fn(_evaluate(args[0]), _evaluate(args[1]))
        elif len(args) == 1:
            fn = UNARY.get(term.name)
            if fn is not None:
                return fn(_evaluate(args[0]))
        if term.name == "." and len(args) == 2 and deref(args[1]) is NIL:
            x = deref(args[0])            # [X]: X, or the code of a one-character atom
            if type(x) is Atom and len(x.name) == 1:
                return ord(x.name)
            return _evaluate(x)
        raise type_error("evaluable", Struct("/", (Atom(term.name), len(args))))
    if t is Atom:
        fn = CONSTANTS.get(term.name)
        if fn is not None:
            return fn()
        raise type_error("evaluable", Struct("/", (term, 0)))
    if t is PString and len(term.value) == 1:
        return ord(term.value)
    raise type_error("evaluable", term)


def compare_numbers(a: Any, b: Any) -> int:
    """Arithmetic comparison; an integer compared with a float is converted
    to a float first (ISO 9.1.3, SWI-Prolog 9.0)."""
    x, y = evaluate(a), evaluate(b)
    if type(x) is not type(y):
        x, y = _as_float(x), _as_float(y)
    return (x > y) - (x < y)


def _as_float(x: Any) -> float:
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf
