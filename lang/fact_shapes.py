"""Fact shapes: one regex per structure of fact, for the runs of a fact file.

The facts of a fact file come in runs of one structure --
`edge(A, B, W, [L], 'T').` a hundred thousand times with other leaves.
lang/fact_reader.py reads each with a dozen regex matches and a loop over
tokens (~15 us); once a structure has been read twice, a *shape* -- the
functors and brackets of that structure as literal text, a capture group at
each leaf -- reads the next fact of it with one match, and the term is put
together from the groups (~4 us).

It reads a text exactly as the fact reader does, and declines (None) where
it might not, so lang/reader.py tries it first and falls back to the fact
reader:

  * functor names are unquoted names followed by '(' (as the reader's
    functor token); list brackets are `[` and `]`;
  * a leaf is one token the fact reader reads as one atomic argument: a
    name, a float `1.5` or `-1.5e3` or an integer `-12` in plain decimal, a
    quoted atom or a string (escapes unescaped as the reader's tokens do),
    `[]` or `{}`; inside an atomic group, so it is the token the reader's
    patterns (the same ones, in the same order) find there, never a
    shorter one;
  * after a leaf or a closing bracket, layout and then the `,`, `)` or `]`
    the structure wants: what the reader requires after an argument;
  * a list of plain leaves (no escapes) of any length is one span, read as
    the reader reads a run of simple arguments (fact_reader._ARG), without
    a trailing comma;
  * anything else -- a float with Inf or NaN, 0x12, 1_000, an exponent
    without a point, a name before '(' -- does not match: the fact reader
    reads it, or declines it as before.

tests/lang/test_fact_reader.py checks shapes against the fact reader and
Lark over generated facts.
"""
from __future__ import annotations

import re
from typing import Any

from . import fact_reader
from .fact_reader import _ARG, _ATOMS, _BIG, _EMPTY_CURLY, _XINT, END, LAYOUT, NAME, QATOM_BODY, STRING_BODY, _number
from .terms import DOT, NIL, Atom, Struct
from .token_text import string_term, unescape

_LEAF = (r"(?>[a-z][A-Za-z0-9_]*|-?\d+\.\d+(?:[eE][+\-]?\d+)?|-?\d+"
         rf"|'(?:{QATOM_BODY})'|\"(?:{STRING_BODY})\"|\[[ \t]*\]|\{{[ \t]*\}})")
# The items of a list of simple arguments, as the reader's run of them
# (fact_reader._RUN, _ARG, their groups made non-capturing), without the
# trailing comma the reader would then decline.
_SIMPLE = re.sub(r"\((?!\?)", "(?:", fact_reader._SIMPLE)
_SPAN = rf"((?:{LAYOUT}(?:{_SIMPLE}){LAYOUT},)*{LAYOUT}(?:{_SIMPLE}){LAYOUT})"
_NAME = re.compile(NAME)
MAX_SHAPES = 256          # shapes kept per read; past it a new structure is read by the fact reader
MAX_LEAVES = 90           # regex groups are limited (100 in older Pythons); bigger facts go the usual way

LEAF, SPAN = 0, 1         # template nodes: (LEAF,), (SPAN,), (name, children) or (None, children): a list


def template(term: Any) -> tuple | None:
    """The structure of a ground fact as a hashable template, or None when a
    shape cannot express it (a quoted functor, a partial list, too big)."""
    leaves = [0]

    def walk(t: Any, depth: int) -> Any:
        if depth > 20:
            return None
        if type(t) is Struct:
            if t.name == DOT and len(t.args) == 2:
                items = []
                while type(t) is Struct and t.name == DOT and len(t.args) == 2:
                    items.append(t.args[0])
                    t = t.args[1]
                if t is not NIL:
                    return None
                if all(type(x) is not Struct for x in items):
                    leaves[0] += 1
                    return (SPAN,)
                children = tuple(walk(x, depth + 1) for x in items)
                return None if None in children else (None, children)
            if not _NAME.fullmatch(t.name):
                return None
            children = tuple(walk(x, depth + 1) for x in t.args)
            return None if None in children else (t.name, children)
        leaves[0] += 1
        return (LEAF,)

    shape = walk(term, 0)
    if shape is None or shape[0] is None or shape[0] in (LEAF, SPAN) or leaves[0] > MAX_LEAVES:
        return None
    return shape


def _pattern(node: tuple) -> str:
    kind = node[0]
    if kind == LEAF:
        return rf"{LAYOUT}({_LEAF}){LAYOUT}"
    if kind == SPAN:
        return rf"{LAYOUT}\[{_SPAN}\]{LAYOUT}"
    inner = ",".join(_pattern(child) for child in node[1])
    if kind is None:
        return rf"{LAYOUT}\[{inner}\]{LAYOUT}"
    return rf"{LAYOUT}{re.escape(kind)}\({inner}\){LAYOUT}"


class Shape:
    """A compiled shape: `read(text, pos)` as fact_reader.read_fact."""

    __slots__ = ("match", "decoders", "build")

    def __init__(self, node: tuple) -> None:
        # The clause starts at pos (layout is skipped before it): no leading layout.
        self.match = re.compile(_pattern(node)[len(LAYOUT):] + END).match
        self.decoders: list[Any] = []
        self.build = _builder(node, self.decoders)

    def read(self, text: str, pos: int, double_quotes: str) -> tuple[Any, int] | None:
        m = self.match(text, pos)
        if m is None:
            return None
        try:
            values = [decode(token, double_quotes) for decode, token in zip(self.decoders, m.groups())]
        except _Decline:
            return None
        return self.build(values), m.end()


class _Decline(Exception):
    """A leaf the fact reader would not take (an escape it rejects)."""


def _builder(node: tuple, decoders: list[Any]) -> Any:
    """A function from the decoded groups to the term of `node`; appends the
    decoder of each of its groups to `decoders`, in the groups' order.
    Closures, not generated source: a shape comes from a file's text."""
    kind = node[0]
    if kind == LEAF or kind == SPAN:
        i = len(decoders)
        decoders.append(_leaf if kind == LEAF else _span)
        return lambda values: values[i]
    first = len(decoders)
    parts = [_builder(child, decoders) for child in node[1]]
    last = len(decoders)
    if kind is not None:
        if all(child[0] in (LEAF, SPAN) for child in node[1]):
            return lambda values: Struct(kind, tuple(values[first:last]))
        return lambda values: Struct(kind, tuple([part(values) for part in parts]))

    def a_list(values: list[Any]) -> Any:
        value = NIL
        for part in reversed(parts):
            value = Struct(DOT, (part(values), value))
        return value
    return a_list


def _leaf(token: str, double_quotes: str) -> Any:
    c = token[0]
    if "a" <= c <= "z":
        return _ATOMS.get(token) or Atom(token)
    if c == "'":
        body = token[1:-1]
        if "\\" in body or "''" in body:
            try:
                body = unescape(body, "'")
            except ValueError:
                raise _Decline() from None
        return Atom(body)
    if c == '"':
        body = token[1:-1]
        if "\\" in body or '""' in body:
            try:
                body = unescape(body, '"')
            except ValueError:
                raise _Decline() from None
        return string_term(body, double_quotes)
    if c == "[":
        return NIL
    if c == "{":
        return _EMPTY_CURLY
    if "." in token:
        return float(token)
    return int(token) if len(token) < _BIG else _number(token, _XINT)


def _span(body: str, double_quotes: str) -> Any:
    items: list[Any] = []
    for word, real, integer, quoted, string, nil, curly in _ARG.findall(body):
        if word:
            items.append(_ATOMS.get(word) or Atom(word))
        elif integer:
            items.append(int(integer) if len(integer) < _BIG else _number(integer, _XINT))
        elif real:
            items.append(float(real))
        elif quoted:
            items.append(Atom(quoted[1:-1]))
        elif string:
            items.append(string_term(string[1:-1], double_quotes))
        elif nil:
            items.append(NIL)
        else:
            items.append(_EMPTY_CURLY)
    value = NIL
    for item in reversed(items):
        value = Struct(DOT, (item, value))
    return value


class Shapes:
    """The shapes of one read: the last one used is tried first; a structure
    gets its shape the second time the fact reader reads it."""

    __slots__ = ("last", "kept", "seen")

    def __init__(self) -> None:
        self.last: Shape | None = None
        self.kept: dict[tuple, Shape] = {}
        self.seen: set[tuple] = set()

    def read(self, text: str, pos: int, double_quotes: str) -> tuple[Any, int] | None:
        last = self.last
        return last.read(text, pos, double_quotes) if last is not None else None

    def learn(self, term: Any) -> None:
        """The fact reader read `term`: the next fact may well have its structure."""
        node = template(term)
        if node is None:
            return
        shape = self.kept.get(node)
        if shape is None:
            if node not in self.seen:
                if len(self.seen) < 4 * MAX_SHAPES:
                    self.seen.add(node)
                return
            if len(self.kept) >= MAX_SHAPES:
                return
            shape = self.kept[node] = Shape(node)
        self.last = shape
