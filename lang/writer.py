"""Terms to text, the way SWI-Prolog 9 writes them.

`writeq` quotes where needed so that reading the text back gives the same
term; `write` does not quote. Operators are written without spaces except
where two tokens would otherwise glue together (`1+ -2`, `- 1`, `a is b`).
"""
from __future__ import annotations

import math
import re
from collections.abc import Iterator
from typing import Any

from .integers import format_int
from .operators import STANDARD, OpTable
from .terms import (
    NIL,
    SAFE_STEPS,
    Atom,
    Goal,
    PString,
    Struct,
    Var,
    count_variables,
    cycle_targets,
    deref,
    mklist,
    rebuild_cut,
    set_deep_text,
    variables_of,
)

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
    from decimal import Decimal  # here, not at every start: most runs print no float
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
    return format_float(value) if isinstance(value, float) else format_int(value)


class Writer:
    """Writes terms as text. Nothing recurses per nesting level: each compound
    being written is a generator that yields the subterms it needs written
    (term, priority, depth) and resumes after them, all driven from one
    explicit stack, so a term nested 10^6 deep prints.

    A cyclic term (a rational tree, which unification without occurs check
    builds) prints as SWI-Prolog prints it, `@(S_1,[S_1=f(S_1)])`; with
    `cycle_names` (the top level's answers) a subterm that is its own
    ancestor prints as the name given for it, or `...`."""

    def __init__(self, quoted: bool = True, ops: OpTable | None = None,
                 ignore_ops: bool = False, var_names: dict[int, str] | None = None,
                 max_depth: int = 0, bare_args: bool = False, spacing: bool = False,
                 cycle_names: dict[int, str] | None = None, numbervars: bool = False) -> None:
        self.quoted = quoted
        self.numbervars = numbervars    # '$VAR'(N) written as a variable name (write/1, print/1)
        # spacing: SWI's spacing(next_argument), a space after argument commas
        # and after the comma operator.
        self.spacing = spacing
        self.sep = ", " if spacing else ","
        # bare_args: arguments need brackets only for `,` and `|` (what the
        # paper's Fig. 2 writes: all(C,L,[..]->[..])); both readers accept it.
        self.bare_args = bare_args
        self.ops = ops or STANDARD
        self.ignore_ops = ignore_ops
        self.var_names = var_names or {}
        self.max_depth = max_depth
        self.cycle_names = cycle_names
        self.path: set[int] = set()     # compounds being written (cycle_names mode)
        self.budget = 0                 # compounds still to write before a cycle check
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

    def arg_priority(self, term: Any) -> int:
        """The priority an argument of a compound or a list element is written
        at: operator atoms stay bare."""
        if type(term) is Var:
            term = deref(term)
        if type(term) is Atom:
            return 1200
        if self.bare_args and not (type(term) is Struct and term.name in (",", "|")
                                   and len(term.args) == 2):
            return 1200
        return 999

    def operand_space(self, arg: Any) -> None:
        """A negative number after a symbol operator needs a space: `1- -1`."""
        arg = deref(arg)
        if isinstance(arg, (int, float)) and arg < 0 and self.out and self.out[-1] and \
                self.out[-1][-1] in _SYMBOL_CHARS:
            self.out.append(" ")

    def write(self, term: Any, max_priority: int, depth: int = 1) -> None:
        """Append `term`'s text to self.out. A term still being written after
        SAFE_STEPS compounds is checked for cycles: a cyclic one is written
        again from the start, factorized."""
        start = len(self.out)
        checking = self.cycle_names is None and not self.max_depth
        try:
            self._run(term, max_priority, depth, SAFE_STEPS if checking else _NEVER)
        except _MaybeCyclic:
            targets = cycle_targets(term)
            del self.out[start:]
            self._run(self._factorized(term, targets) if targets else term, max_priority, depth, _NEVER)

    def _run(self, term: Any, max_priority: int, depth: int, budget: int) -> None:
        self.budget = budget
        task = self.term(term, max_priority, depth)
        if task is None:
            return
        # Each generator yields the generator of a compound subterm to write
        # before it goes on; atomic subterms it writes itself.
        stack = [task]
        while stack:
            sub = next(stack[-1], None)
            if sub is None:
                stack.pop()
            else:
                stack.append(sub)

    def term(self, term: Any, max_priority: int, depth: int) -> Iterator | None:
        """Write an atomic term now; for a compound, the generator that writes it."""
        if type(term) is Var:
            term = deref(term)
        if self.max_depth and depth > self.max_depth:
            self.emit("...")
            return None
        kind = type(term)
        if kind is Struct or kind is Goal:
            self.budget -= 1
            if self.budget < 0:
                raise _MaybeCyclic()
            if self.cycle_names is not None:
                if id(term) in self.path:
                    self.emit(self.cycle_names.get(id(term), "..."))
                    return None
                return self._on_path(term, self.struct(term, max_priority, depth))
            return self.struct(term, max_priority, depth)
        if kind is Var:
            self.emit(self.var_name(term))
        elif kind is int:
            self.emit(format_int(term))
        elif kind is float:
            self.emit(format_float(term))
        elif kind is Atom:
            name = term.name
            if max_priority < 1200 and self.ops.is_op(name) and name not in ("[]", "{}", "!", ","):
                # An operator atom as an operand is bracketed, as SWI does: (-)=a.
                self.emit("(")
                self.atom(name)
                self.emit(")")
            elif name == "," and self.quoted:
                self.emit("','")
            elif name == "[]" and term is not NIL and self.quoted:
                self.emit("'[]'")
            else:
                self.atom(name)
        elif kind is PString:
            self.emit(quote_text(term.value, '"') if self.quoted else term.value)
        else:
            self.emit(str(term))
        return None

    def _on_path(self, term: Struct, task: Iterator) -> Iterator:
        """cycle_names mode: `term` is an ancestor of what `task` writes."""
        self.path.add(id(term))
        yield from task
        self.path.discard(id(term))

    def struct(self, term: Struct, max_priority: int, depth: int) -> Iterator:
        name, args = term.name, term.args
        if self.numbervars and name == "$VAR" and len(args) == 1:
            n = deref(args[0])
            if type(n) is int and n >= 0 or type(n) is Atom:
                self.emit(_letter_name(n) if type(n) is int else n.name)
                return
        if name == "." and len(args) == 2:
            return self.list(term, depth)
        if self.ignore_ops:
            return self.canonical(term, depth)
        if name == "{}" and len(args) == 1:
            return self.curly(term, depth)
        if len(args) == 2 and name in self.ops.infix:
            return self.infix(term, max_priority, depth)
        if len(args) == 1 and name in self.ops.prefix:
            return self.prefix(term, max_priority, depth)
        if len(args) == 1 and name in self.ops.postfix:
            return self.postfix(term, max_priority, depth)
        return self.canonical(term, depth)

    def curly(self, term: Struct, depth: int) -> Iterator:
        self.emit("{")
        task = self.term(term.args[0], 1200, depth + 1)
        if task is not None:
            yield task
        self.emit("}")

    def infix(self, term: Struct, max_priority: int, depth: int) -> Iterator:
        name, args = term.name, term.args
        priority, kind = self.ops.infix[name]
        left_max = priority if kind == "yfx" else priority - 1
        right_max = priority if kind == "xfy" else priority - 1
        open_paren = priority > max_priority
        if open_paren:
            self.emit("(")
        task = self.term(args[0], left_max, depth + 1)
        if task is not None:
            yield task
        if name == ",":
            self.out.append(self.sep)
        elif name == "|":
            self.out.append(name)
        elif _LETTER_ATOM.match(name):
            self.out.append(" ")
            self.out.append(name)
            self.out.append(" ")
        else:
            self.emit(format_atom(name, self.quoted))
        self.operand_space(args[1])
        task = self.term(args[1], right_max, depth + 1)
        if task is not None:
            yield task
        if open_paren:
            self.emit(")")

    def prefix(self, term: Struct, max_priority: int, depth: int) -> Iterator:
        name = term.name
        priority, kind = self.ops.prefix[name]
        arg_max = priority if kind == "fy" else priority - 1
        open_paren = priority > max_priority
        if open_paren:
            self.emit("(")
        self.emit(format_atom(name, self.quoted))
        arg = deref(term.args[0])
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
            self.operand_space(arg)
            task = self.term(arg, arg_max, depth + 1)
            if task is not None:
                yield task
            if mark < len(self.out) and name in ("-", "+") and self.out[mark][:1].isdigit():
                self.out.insert(mark, " ")      # - (1^2) is not (-1)^2
            elif mark < len(self.out) and self.out[mark].startswith("("):
                # `- (a,b)` differs from `-(a,b)`: functional notation needs no space.
                self.out.insert(mark, " ")
        if open_paren:
            self.emit(")")

    def postfix(self, term: Struct, max_priority: int, depth: int) -> Iterator:
        name = term.name
        priority, kind = self.ops.postfix[name]
        arg_max = priority if kind == "yf" else priority - 1
        open_paren = priority > max_priority
        if open_paren:
            self.emit("(")
        task = self.term(term.args[0], arg_max, depth + 1)
        if task is not None:
            yield task
        self.emit(format_atom(name, self.quoted))
        if open_paren:
            self.emit(")")

    def canonical(self, term: Struct, depth: int) -> Iterator:
        self.emit(format_atom(term.name, self.quoted))
        self.out.append("(")
        for i, arg in enumerate(term.args):
            if i:
                self.out.append(self.sep)
            task = self.term(arg, self.arg_priority(arg), depth + 1)
            if task is not None:
                yield task
        self.out.append(")")

    def list(self, term: Any, depth: int) -> Iterator:
        """Elements one after another (a million-element list is one loop);
        with max_depth, element k counts as depth + k, as SWI-Prolog writes
        `[1,2|...]`. A tail that is a cell already written closes a cycle."""
        self.emit("[")
        out, sep, write, priority = self.out, self.sep, self.term, self.arg_priority
        cells: set[int] = set()
        tracking = self.cycle_names is not None
        k = 0
        while True:
            head, tail = term.args
            if k:
                out.append(sep)
            task = write(head, priority(head), depth + 1)
            if task is not None:
                yield task
            k += 1
            if type(tail) is Var:
                tail = deref(tail)
            if type(tail) is Struct and tail.name == "." and len(tail.args) == 2:
                self.budget -= 1
                if self.budget < 0:
                    raise _MaybeCyclic()
                if self.max_depth and depth + k >= self.max_depth:
                    out.append("|")
                    self.emit("...")
                    break
                if tracking:
                    cells.add(id(term))
                    self.path.add(id(term))
                    if id(tail) in self.path:
                        out.append("|")
                        self.emit(self.cycle_names.get(id(tail), "..."))
                        break
                term = tail
                continue
            if tail is NIL:
                break
            out.append("|")
            task = write(tail, priority(tail), depth + 1)
            if task is not None:
                yield task
            break
        out.append("]")
        self.path.difference_update(cells)

    def _factorized(self, term: Any, targets: list[Struct]) -> Any:
        """`@(Skeleton, [S_1=Value, ...])`: each compound a cycle returns to is
        replaced by a variable named S_k, numbered in order of discovery."""
        names = dict(self.var_names)
        holes: dict[int, Var] = {}
        for k, target in enumerate(targets, 1):
            v = holes[id(target)] = Var()
            names[id(v)] = f"S_{k}"
        self.var_names = names

        def cut(t: Any, top: bool) -> Any:
            # Inside a binding's value the compound itself is written whole
            # once (top), and as its variable where the cycle returns to it.
            first = [top]

            def hole(s: Any) -> Any:
                if first[0]:
                    first[0] = False
                    return None
                return holes.get(id(s))
            return rebuild_cut(t, hole)
        bindings = [Struct("=", (holes[id(s)], cut(s, True))) for s in targets]
        return Struct("@", (cut(term, False), mklist(bindings)))


_NEVER = 1 << 62


class _MaybeCyclic(Exception):
    """Raised inside Writer.write when a term is big enough to check for cycles."""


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
    targets = cycle_targets(term)
    if targets:
        term = Writer()._factorized(term, targets)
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


# repr() of a term too deep for Python's recursion shows the writer's text
# (terms.py cannot import this module: the writer is built on terms).
set_deep_text(writeq)
