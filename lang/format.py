"""format/2 directives as SWI-Prolog implements them, including column stops
(`~t`, `~|`, `~+`) which classic report-printing programs use."""
from __future__ import annotations

from typing import Any

from . import arith
from .iso_errors import PrologThrow
from .terms import Atom, PString, Struct, Var, to_list
from .textutil import text_of
from .writer import Writer, format_int


def _format_error(message: str) -> PrologThrow:
    return PrologThrow(Struct("error", (Struct("format", (PString(message),)), Var())))


def format_text(engine: Any, fmt: str, args: Any, column: int = 0) -> str:
    """The text format/2 writes; `column` is where the output stream's
    current line already is, for the column stops."""
    items = to_list(args)
    queue = list(items) if items is not None else [args]
    out: list[str] = []          # text of the current line segment
    fills: list[tuple[int, str]] = []   # fill points in the current segment: (index into out, char)
    last_stop = 0                # column of the last column stop
    done: list[str] = []

    def text_so_far() -> str:
        return "".join(done) + "".join(out)

    def current_column() -> int:
        text = text_so_far()
        nl = text.rfind("\n")
        return len(text) - (nl + 1) + (column if nl < 0 else 0)

    def next_arg() -> Any:
        if not queue:
            raise _format_error("not enough arguments")
        return queue.pop(0)

    def column_stop(target: int) -> None:
        nonlocal out, fills, last_stop
        segment = "".join(out)
        col_before = current_column() - len(segment)
        width = target - col_before
        pad = width - len(segment)
        if pad > 0:
            if not fills:
                segment = segment + " " * pad
            else:
                # Distribute padding over the fill points (all to the first is SWI's usual case).
                pieces = []
                prev = 0
                per, extra = divmod(pad, len(fills))
                for k, (pos, ch) in enumerate(fills):
                    seg_pos = len("".join(out[:pos]))
                    pieces.append(segment[prev:seg_pos])
                    pieces.append(ch * (per + (1 if k < extra else 0)))
                    prev = seg_pos
                pieces.append(segment[prev:])
                segment = "".join(pieces)
        done.append(segment)
        out = []
        fills = []
        last_stop = target

    i, n = 0, len(fmt)
    while i < n:
        c = fmt[i]
        if c != "~":
            out.append(c)
            if c == "\n":
                done.append("".join(out))
                out, fills, last_stop = [], [], 0
            i += 1
            continue
        i += 1
        if i >= n:
            raise _format_error("truncated format")
        numarg = None
        if fmt[i] == "*":
            numarg = arith.evaluate(next_arg())
            if type(numarg) is not int or numarg < 0:
                raise _format_error("~* expects a non-negative integer argument")
            i += 1
        elif fmt[i] == "`":
            if i + 2 >= n:
                raise _format_error("truncated format")
            numarg = ord(fmt[i + 1])
            i += 2
        else:
            j = i
            while j < n and fmt[j].isdigit():
                j += 1
            if j > i:
                numarg = int(fmt[i:j])
                i = j
        if i >= n:
            raise _format_error("truncated format")
        d = fmt[i]
        i += 1
        if d == "w":
            out.append(Writer(False, engine.ops).text(next_arg()))
        elif d == "p":
            out.append(Writer(True, engine.ops).text(next_arg()))
        elif d == "q":
            out.append(Writer(True, engine.ops).text(next_arg()))
        elif d == "a":
            out.append(text_of(next_arg()))
        elif d == "d" or d == "D":
            v = arith.evaluate(next_arg())
            if type(v) is not int:
                raise PrologThrow(Struct("error", (Struct("format_argument_type", (Atom(d), v)), Var())))
            s = format_int(abs(v))
            frac = ""
            if numarg:
                s = s.rjust(numarg + 1, "0")
                s, frac = s[:-numarg], "." + s[-numarg:]
            if d == "D":
                s = f"{int(s):,}"
            out.append(("-" if v < 0 else "") + s + frac)
        elif d in "feg":
            v = arith.evaluate(next_arg())
            prec = 6 if numarg is None else numarg
            out.append(f"{float(v):.{prec}{d}}")
        elif d == "n":
            for _ in range(numarg or 1):
                out.append("\n")
            done.append("".join(out))
            out, fills, last_stop = [], [], 0
        elif d == "c":
            code = arith.evaluate(next_arg())
            out.append(_char(code) * (numarg or 1))
        elif d in "rR":
            v = arith.evaluate(next_arg())
            base = 8 if numarg is None else numarg
            if type(v) is not int:
                raise PrologThrow(Struct("error", (Struct("format_argument_type", (Atom(d), v)), Var())))
            if not 2 <= base <= 36:
                raise _format_error(f"~{d}: radix must be 2..36")
            text = _radix(v, base)
            out.append(text.upper() if d == "R" else text)
        elif d == "s":
            out.append(text_of(next_arg(), "list"))
        elif d == "e":
            out.append(f"{float(arith.evaluate(next_arg())):e}")
        elif d == "i":
            next_arg()
        elif d == "~":
            out.append("~")
        elif d == "t":
            fills.append((len(out), _char(numarg) if numarg else " "))
        elif d == "|":
            column_stop(numarg if numarg is not None else current_column())
        elif d == "+":
            column_stop(last_stop + (numarg if numarg is not None else 8))
        else:
            raise PrologThrow(Struct("error", (Struct("existence_error", (Atom("format_character"), Atom(d))),
                                               Var())))
    if queue:
        raise _format_error("too many arguments")
    done.append("".join(out))
    return "".join(done)


def _char(code: Any) -> str:
    if type(code) is not int or not 0 <= code <= 0x10FFFF:
        raise _format_error("~c expects a character code")
    return chr(code)


def _radix(v: int, base: int) -> str:
    digits = "0123456789abcdefghijklmnopqrstuvwxyz"
    if v == 0:
        return "0"
    sign = "-" if v < 0 else ""
    v = abs(v)
    out = []
    while v:
        v, r = divmod(v, base)
        out.append(digits[r])
    return sign + "".join(reversed(out))
