"""Integers of any size to and from decimal text in subquadratic time.

CPython 3.11 converts between int and str in quadratic time: printing
2**100000000 (30 million digits) or reading a ten-million-digit literal
takes hours. Both directions split the number (by powers of two when
writing, through the decimal module whose multiplication is subquadratic,
as CPython 3.12's _pylong does; by halves of the text when reading, with
Karatsuba products), so either takes seconds."""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from decimal import Decimal

# decimal is imported by the writing of a huge integer only: every start
# imports this module, few print 18,000 digits.

_SMALL_DIGITS = 3000        # below this, int(str) is fast enough
_SMALL_INT_BITS = 60_000    # below this (about 18,000 digits), str(int) is
_SMALL_BITS = 128           # the leaves of the split when writing


def format_int(value: int) -> str:
    """Decimal digits of an integer of any size (CPython 3.12's
    _pylong.int_to_decimal_string, for 3.11)."""
    if value.bit_length() < _SMALL_INT_BITS:
        return str(value)
    import decimal
    with decimal.localcontext() as ctx:
        ctx.prec = decimal.MAX_PREC
        ctx.Emax = decimal.MAX_EMAX
        ctx.Emin = decimal.MIN_EMIN
        ctx.traps[decimal.Inexact] = True
        text = str(_to_decimal(abs(value), abs(value).bit_length(), {}))
    return "-" + text if value < 0 else text


def _power_of_two(w: int, memo: dict[int, Decimal]) -> Decimal:
    hit = memo.get(w)
    if hit is None:
        if w <= _SMALL_BITS:
            from decimal import Decimal
            hit = Decimal(2) ** w
        elif w - 1 in memo:
            hit = memo[w - 1] + memo[w - 1]
        else:
            half = w >> 1
            hit = _power_of_two(half, memo) * _power_of_two(w - half, memo)
        memo[w] = hit
    return hit


def _to_decimal(n: int, bits: int, memo: dict[int, Decimal]) -> Decimal:
    """n (< 2**bits) exactly; the recursion is log2(bits) deep."""
    if bits <= _SMALL_BITS:
        from decimal import Decimal
        return Decimal(n)
    half = bits >> 1
    hi = n >> half
    lo = n - (hi << half)
    return _to_decimal(lo, half, memo) + _to_decimal(hi, bits - half, memo) * _power_of_two(half, memo)


def decimal_int(digits: str) -> int:
    """The value of a string of decimal digits (no sign, no underscores)."""
    if len(digits) <= _SMALL_DIGITS:
        return int(digits)
    powers: dict[int, int] = {}

    def power(k: int) -> int:
        hit = powers.get(k)
        if hit is None:
            hit = powers[k] = 10 ** k
        return hit

    def value(a: int, b: int) -> int:
        if b - a <= _SMALL_DIGITS:
            return int(digits[a:b])
        mid = (a + b + 1) // 2
        return value(a, mid) * power(b - mid) + value(mid, b)

    return value(0, len(digits))
