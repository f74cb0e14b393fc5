"""Terms to text, the way SWI-Prolog 9 writes them.

`writeq` quotes where needed so that reading the text back gives the same
term; `write` does not quote. Operators are written without spaces except
where two tokens would otherwise glue together (`1+ -2`, `- 1`, `a is b`).
"""
from __future__ import annotations

import math
import re
from decimal import Decimal
from typing import Any

from .operators import STANDARD, OpTable
from .terms import NIL, Atom, PString, Struct, Var, count_variables, deref, variables_of

_SOLO = {"!", ";", "[]", "{}", ","}
_LETTER_ATOM = re.compile(r"[a-z][A-Za-z0-9_]*\Z")
_SYMBOL_CHARS = set("+-*/\\^<>=~:.?@#&$")
_ALNUM = re.compile(r"[A-Za-z0-9_]")


def atom_needs_quotes(name: str) -> bool:
    if _LETTER_ATOM.match(name):
        return False
    if name and all(c in _SYMBOL_CHARS for c in name):
        return False
    if name in ("!", ";", "[]", "{}"):
        return False
    return True


_QUOTE_ESCAPES = {"\\": "\\\\", "\n": "\\n", "\t": "\\t", "\r": "\\r", "\a": "\\a",
                  "\b": "\\b", "\f": "\\f", "\v": "\\v", "\0": "\\000\\"}


def quote_text(text: str, quote: str) -> str:
    out = [quote]
    for ch in text:
        if ch == quote:
            out.append("\\" + quote)
        elif ch in _QUOTE_ESCAPES:
            out.append(_QUOTE_ESCAPES[ch])
        elif ord(ch) < 32 or ord(ch) == 127:
            out.append(f"\\x{ord(ch):x}\\")
        else:
            out.append(ch)
    out.append(quote)
    return "".join(out)


def format_atom(name: str, quoted: bool) -> str:
    if quoted and atom_needs_quotes(name):
        return quote_text(name, "'")
    return name


def format_float(value: float) -> str:
    """SWI-Prolog's float syntax: the shortest digits that read back, positional
    for exponents in [-4, 15), otherwise `d.ddde+XX` / `d.ddde-X`."""
    if math.isinf(value):
        return "1.0Inf" if value > 0 else "-1.0Inf"
    if math.isnan(value):
        return "1.5NaN"
    dec = Decimal(repr(value))
    sign, digits, exponent = dec.as_tuple()
    exp10 = len(digits) + exponent - 1
    prefix = "-" if sign else ""
    if -4 <= exp10 < 15:
        text = format(abs(dec), "f")
        if "." not in text:
            text += ".0"
        return prefix + text
    text = "".join(map(str, digits)).rstrip("0") or "0"
    mantissa = text[0] + "." + (text[1:] or "0")
    return f"{prefix}{mantissa}e{'+' if exp10 > 0 else '-'}{abs(exp10)}"


def format_number(value: int | float) -> str:
    return format_float(value) if isinstance(value, float) else str(value)


class Writer:
    def __init__(self, quoted: bool = True, ops: OpTable | None = None,
                 ignore_ops: bool = False, var_names: dict[int, str] | None = None,
                 max_depth: int = 0, bare_args: bool = False, spacing: bool = False,
                 numbervars: bool = False) -> None:
        self.quoted = quoted
        self.numbervars = numbervars    # '$VAR'(N) written as a variable name (write/1, print/1)
        # spacing: SWI's spacing(next_argument), a space after argument commas.
        self.sep = ", " if spacing else ","
        # bare_args: arguments need brackets only for `,` and `|` (what the
        # paper's Fig. 2 writes: all(C,L,[..]->[..])); both readers accept it.
        self.bare_args = bare_args
        self.ops = ops or STANDARD
        self.ignore_ops = ignore_ops
        self.var_names = var_names or {}
        self.max_depth = max_depth
        self.out: list[str] = []

    # Gluing: a space goes between two tokens that would read back as one.
    def emit(self, text: str) -> None:
        if not text:
            return
        if self.out:
            prev = self.out[-1]
            if prev and _glues(prev[-1], text[0]):
                self.out.append(" ")
        self.out.append(text)

    def text(self, term: Any) -> str:
        self.out = []
        self.write(term, 1200)
        return "".join(self.out)

    def var_name(self, v: Var) -> str:
        name = self.var_names.get(id(v))
        if name is not None:
            return name
        return f"_{id(v) >> 4}"

    def atom(self, name: str) -> None:
        text = format_atom(name, self.quoted)
        self.emit(text)

    def write_arg(self, term: Any, depth: int) -> None:
        """An argument of a compound or a list element: operator atoms stay bare."""
        term = deref(term)
        if type(term) is Atom:
            self.write(term, 1200, depth)
        elif self.bare_args and not (type(term) is Struct and term.name in (",", "|")
                                     and len(term.args) == 2):
            self.write(term, 1200, depth)
        else:
            self.write(term, 999, depth)

    def write(self, term: Any, max_priority: int, depth: int = 0) -> None:
        term = deref(term)
        if self.max_depth and depth > self.max_depth:
            self.emit("...")
            return
        kind = type(term)
        if kind is Var:
            self.emit(self.var_name(term))
        elif kind is int:
            self.emit(str(term))
        elif kind is float:
            self.emit(format_float(term))
        elif kind is Atom:
            name = term.name
            if max_priority < 1200 and self.ops.is_op(name) and name not in ("[]", "{}", "!", ","):
                # An operator atom as an operand is bracketed, as SWI does: (-)=a.
                self.emit("(")
                self.atom(name)
                self.emit(")")
                return
            if name == "," and self.quoted:
                self.emit("','")
                return
            if name == "[]" and term is not NIL and self.quoted:
                self.emit("'[]'")
                return
            self.atom(name)
        elif kind is PString:
            self.emit(quote_text(term.value, '"') if self.quoted else term.value)
        elif kind is Struct:
            self.struct(term, max_priority, depth)
        else:
            self.emit(str(term))

    def struct(self, term: Struct, max_priority: int, depth: int) -> None:
        name, args = term.name, term.args
        if self.numbervars and name == "$VAR" and len(args) == 1:
            n = deref(args[0])
            if type(n) is int and n >= 0 or type(n) is Atom:
                self.emit(_letter_name(n) if type(n) is int else n.name)
                return
        if name == "." and len(args) == 2:
            self.list(term, depth)
            return
        if self.ignore_ops:
            self.canonical(term, depth)
            return
        if name == "{}" and len(args) == 1:
            self.emit("{")
            self.write(args[0], 1200, depth + 1)
            self.emit("}")
            return
        if len(args) == 2 and name in self.ops.infix:
            priority, kind = self.ops.infix[name]
            left_max = priority if kind == "yfx" else priority - 1
            right_max = priority if kind == "xfy" else priority - 1
            open_paren = priority > max_priority
            if open_paren:
                self.emit("(")
            self.write(args[0], left_max, depth + 1)
            if name in (",", "|"):
                self.out.append(name)
            elif _LETTER_ATOM.match(name):
                self.out.append(" ")
                self.out.append(name)
                self.out.append(" ")
            else:
                self.emit(format_atom(name, self.quoted))
            self.write_operand(args[1], right_max, depth + 1)
            if open_paren:
                self.emit(")")
            return
        if len(args) == 1 and name in self.ops.prefix:
            priority, kind = self.ops.prefix[name]
            arg_max = priority if kind == "fy" else priority - 1
            open_paren = priority > max_priority
            if open_paren:
                self.emit("(")
            self.emit(format_atom(name, self.quoted))
            arg = deref(args[0])
            if name == "-" and isinstance(arg, (int, float)) and not arg < 0:
                # -(1) is not the number -1: keep them apart.
                self.out.append(" ")
                self.emit(format_number(arg))
            elif type(arg) is Atom and self.ops.is_op(arg.name):
                self.out.append(" ")
                self.emit("(")
                self.atom(arg.name)
                self.emit(")")
            else:
                mark = len(self.out)
                self.write_operand(arg, arg_max, depth + 1)
                if mark < len(self.out) and name in ("-", "+") and self.out[mark][:1].isdigit():
                    self.out.insert(mark, " ")      # - (1^2) is not (-1)^2
                elif mark < len(self.out) and self.out[mark].startswith("("):
                    # `- (a,b)` differs from `-(a,b)`: functional notation needs no space.
                    self.out.insert(mark, " ")
            if open_paren:
                self.emit(")")
            return
        if len(args) == 1 and name in self.ops.postfix:
            priority, kind = self.ops.postfix[name]
            arg_max = priority if kind == "yf" else priority - 1
            open_paren = priority > max_priority
            if open_paren:
                self.emit("(")
            self.write(args[0], arg_max, depth + 1)
            self.emit(format_atom(name, self.quoted))
            if open_paren:
                self.emit(")")
            return
        self.canonical(term, depth)

    def write_operand(self, arg: Any, max_priority: int, depth: int) -> None:
        arg = deref(arg)
        if isinstance(arg, (int, float)) and arg < 0 and self.out and self.out[-1] and \
                self.out[-1][-1] in _SYMBOL_CHARS:
            self.out.append(" ")
        self.write(arg, max_priority, depth)

    def canonical(self, term: Struct, depth: int) -> None:
        self.emit(format_atom(term.name, self.quoted))
        self.out.append("(")
        for i, arg in enumerate(term.args):
            if i:
                self.out.append(self.sep)
            self.write_arg(arg, depth + 1)
        self.out.append(")")

    def list(self, term: Any, depth: int) -> None:
        self.emit("[")
        first = True
        while True:
            head, tail = term.args
            if not first:
                self.out.append(self.sep)
            self.write_arg(head, depth + 1)
            first = False
            tail = deref(tail)
            if type(tail) is Struct and tail.name == "." and len(tail.args) == 2:
                term = tail
                continue
            if tail is NIL:
                break
            self.out.append("|")
            self.write_arg(tail, depth + 1)
            break
        self.out.append("]")


def _glues(a: str, b: str) -> bool:
    if _ALNUM.match(a) and _ALNUM.match(b):
        return True
    return a in _SYMBOL_CHARS and b in _SYMBOL_CHARS


def writeq(term: Any, ops: OpTable | None = None, var_names: dict[int, str] | None = None) -> str:
    return Writer(True, ops, var_names=var_names).text(term)


def write(term: Any, ops: OpTable | None = None) -> str:
    return Writer(False, ops).text(term)


def write_canonical(term: Any) -> str:
    """Canonical form; variables as SWI writes them: `_` once, `A`, `B`... shared."""
    counts = count_variables(term)
    order = variables_of(term)
    names: dict[int, str] = {}
    k = 0
    for v in order:
        if counts[id(v)] == 1:
            names[id(v)] = "_"
        else:
            names[id(v)] = _letter_name(k)
            k += 1
    return Writer(True, ignore_ops=True, var_names=names).text(term)


def _letter_name(k: int) -> str:
    return chr(ord("A") + k % 26) + (str(k // 26) if k >= 26 else "")
