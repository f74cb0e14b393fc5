"""Fact shapes: one regex per structure of fact, for the runs of a fact file.

The facts of a fact file come in runs of one structure --
`edge(A, B, W, [L], 'T').` a hundred thousand times with other leaves.
lang/fact_reader.py reads each with a dozen regex matches and a loop over
tokens (~15 us); once it has read two facts of one structure in a row, a
*shape* -- the functors and brackets of that structure as literal text, a
capture group at each leaf -- reads the next facts of it with one match
each, the term put together from the groups (~4 us).

It reads a text exactly as the fact reader does, and declines (None) where
it might not, so lang/reader.py tries it first and falls back to the fact
reader:

  * functor names are unquoted names followed by '(' (as the reader's
    functor token); list brackets are `[` and `]`;
  * a leaf is one token the fact reader reads as one atomic argument: a
    name, a float `1.5` or `-1.5e3` or an integer `-12` in plain decimal, a
    quoted atom or a string (without backslashes, a doubled quote being one
    quote, unless the structure's text had a backslash: then as the
    reader's tokens take quoted text), `[]` or `{}`: the whole token the
    reader reads there, never a shorter one, since layout and a delimiter
    must follow;
  * after a leaf or a closing bracket, layout and then the `,`, `)` or `]`
    the structure wants: what the reader requires after an argument;
  * a list of plain leaves (no escapes) of any length is one span, read as
    the reader reads a run of simple arguments (fact_reader.simple_runs), without
    a trailing comma;
  * a token that is none of these -- a float with Inf or NaN, 0x12, 1_000,
    an exponent without a point, an escape the reader rejects, a name
    before '(' -- fails the match or the check: the fact reader reads the
    fact, or declines it as before.

tests/lang/test_fact_shapes.py checks shapes against the fact reader and
Lark over generated facts.
"""
from __future__ import annotations

import re
from typing import Any

from . import fact_reader
from .fact_reader import (
    _ATOMS,
    _BIG,
    _EMPTY_CURLY,
    _XINT,
    END,
    LAYOUT,
    NAME,
    QATOM_BODY,
    STRING_BODY,
    _number,
    simple_runs,
    simple_values,
)
from .terms import DOT, NIL, Atom, Struct
from .token_text import string_term, unescape

# A leaf's token, wide enough to hold each leaf the reader takes there and
# cheap to compile (a shape has one per leaf: Python compiles a regex at
# ~4 us a character); what it matches is checked token by token (_leaf).
# Quoted text is taken without backslashes (escapes: the fact reader), so
# its extent is the reader's; a name or a number is followed by layout and
# a delimiter, so it is the whole token the reader reads there.
_LEAF = (r"(?>[a-z][A-Za-z0-9_]*|-?\d[\w.+\-]*|'(?:[^'\\\n]|'')*'|\"(?:[^\"\\\n]|\"\")*\""
         r"|\[[ \t]*\]|\{[ \t]*\})")
# The same where the facts have escapes: quoted text as the reader's tokens
# take it (QATOM_BODY, STRING_BODY; their first match, inside the atomic
# group), unescaped as they are. Only for a structure whose text had a
# backslash: these take several times as long to compile.
_LEAF_ESCAPES = (rf"(?>[a-z][A-Za-z0-9_]*|-?\d[\w.+\-]*|'(?:{QATOM_BODY})'|\"(?:{STRING_BODY})\""
                 r"|\[[ \t]*\]|\{[ \t]*\})")
_NUMBER = re.compile(r"-?\d+\.\d+(?:[eE][+\-]?\d+)?|-?\d+")      # the reader's plain decimal numbers
# The items of a list of simple arguments, as the reader's run of them
# (fact_reader.simple_runs, their groups made non-capturing), without the
# trailing comma the reader would then decline.
_SIMPLE = re.sub(r"\((?!\?)", "(?:", fact_reader._SIMPLE)
_SPAN = rf"((?:{LAYOUT}(?:{_SIMPLE}){LAYOUT}(?:,(?!{LAYOUT}\])|(?=\])))+)"
_NAME = re.compile(NAME)
MAX_SHAPES = 64           # shapes compiled per read; past it a new structure is read by the fact reader
PROBATION = 128           # facts the fact reader reads before shapes that do not pay are turned off
FREE_SHAPES = 4           # shapes compiled whatever the hits so far
PAYBACK = 600             # hits per shape compiled past those
MAX_LEAVES = 90           # regex groups are limited (100 in older Pythons); bigger facts go the usual way

LEAF, SPAN = 0, 1         # template nodes: (LEAF,), (SPAN,), (name, children) or (None, children): a list
ESCAPES = 2               # (ESCAPES, node): a structure whose text had a backslash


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


def _pattern(node: tuple, leaf: str) -> str:
    kind = node[0]
    if kind == LEAF:
        return rf"{LAYOUT}({leaf}){LAYOUT}"
    if kind == SPAN:
        return rf"{LAYOUT}\[{_SPAN}\]{LAYOUT}"
    inner = ",".join(_pattern(child, leaf) for child in node[1])
    if kind is None:
        return rf"{LAYOUT}\[{inner}\]{LAYOUT}"
    return rf"{LAYOUT}{re.escape(kind)}\({inner}\){LAYOUT}"


class Shape:
    """A compiled shape: `read(text, pos)` as fact_reader.read_fact."""

    __slots__ = ("match", "decoders", "build")

    def __init__(self, node: tuple, escapes: bool = False) -> None:
        # The clause starts at pos (layout is skipped before it): no leading layout.
        self.match = re.compile(_pattern(node, _LEAF_ESCAPES if escapes else _LEAF)[len(LAYOUT):] + END).match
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
    if c == "'" or c == '"':
        body = token[1:-1]
        if "\\" in body:
            try:
                body = unescape(body, c)
            except ValueError:
                raise _Decline() from None      # an escape the reader rejects: it declines the fact
        else:
            body = body.replace(c + c, c)
        return Atom(body) if c == "'" else string_term(body, double_quotes)
    if c == "[":
        return NIL
    if c == "{":
        return _EMPTY_CURLY
    if not _NUMBER.fullmatch(token):
        raise _Decline()                # 0x1F, 1.0Inf, 1e5, 1_000: the fact reader's
    if "." in token:
        return float(token)
    return int(token) if len(token) < _BIG else _number(token, _XINT)


def _span(body: str, double_quotes: str) -> Any:
    items: list[Any] = []
    simple_values(simple_runs()[1].findall(body), double_quotes, items)
    value = NIL
    for item in reversed(items):
        value = Struct(DOT, (item, value))
    return value


class Shapes:
    """The shapes of one read. The last one used is tried first; a structure
    gets its shape when the fact reader reads two facts of it in a row (a
    run is coming, and the regex is worth compiling). Where shapes do not
    pay -- the structures vary from fact to fact, so most facts go to the
    fact reader anyway, after a failed match and a template -- they are
    turned off for the rest of the read: the text costs what it did
    without them (bench/consult.py --varied)."""

    __slots__ = ("last", "kept", "previous", "hits", "misses", "off")

    def __init__(self) -> None:
        self.last: Shape | None = None
        self.kept: dict[tuple, Shape] = {}
        self.previous: tuple | None = None    # the template of the fact the fact reader read last
        self.hits = 0
        self.misses = 0                       # facts the fact reader read while shapes were on
        self.off = False

    def read(self, text: str, pos: int, double_quotes: str) -> tuple[Any, int] | None:
        last = self.last
        if last is None:
            return None
        got = last.read(text, pos, double_quotes)
        if got is not None:
            self.hits += 1
        return got

    def learn(self, term: Any, text: str, start: int, end: int) -> None:
        """The fact reader read `term` from text[start:end] (the last shape,
        if any, did not)."""
        if self.off:
            return
        self.misses += 1
        if self.misses >= PROBATION and self.misses > self.hits:
            self.off = True
            self.last = None
            return
        node = template(term)
        if node is not None and text.find("\\", start, end) >= 0:
            node = (ESCAPES, node)
        if node is None or node != self.previous:
            self.previous = node
            return
        shape = self.kept.get(node)
        if shape is None:
            # Compiling a shape's regex takes ~5 ms (Python's re), the time of
            # ~600 facts' gain: past the first few, a new one must be paid for
            # by the hits so far.
            n = len(self.kept)
            if n >= MAX_SHAPES or n >= FREE_SHAPES and self.hits < PAYBACK * (n - FREE_SHAPES + 1):
                return
            shape = self.kept[node] = Shape(node[1], True) if node[0] == ESCAPES else Shape(node)
        self.last = shape
