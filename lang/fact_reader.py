"""The fast path of the reader: ground facts in operator-free syntax.

Most of a big fact file is clauses like `edge(n1, 'N 2', -3, 1.5e3, "s", [a, f(b)]).`
Lark's LALR parser spends ~130 us on each; this scanner reads them with one
compiled regex per token and a loop with an explicit stack (no recursion, so
depth is no limit), ~10x faster. lang/reader.py's read_items tries it at
each clause start and gives Lark every clause it declines.

It accepts a clause only when the Lark path is certain to read it as the same
term, whatever the operator table says:

  * the clause is a name, a quoted atom or a compound `name(...)` (no space
    before the bracket), ended by '.' followed by layout, '%' or the end;
  * arguments and list elements are each one token or one compound/list:
    names, quoted atoms, decimal, 0x/0o/0b and float literals, `-` glued to a
    number (the reader's negative literal, whatever `-` is declared as),
    double-quoted strings, `[]`, `{}`, `[a, b]`, nested compounds;
  * layout between tokens is spaces, tabs, form feeds, CR and newlines.

A lone name in an argument position is read as that atom by the Lark path
even when it is declared an operator (`f(spy)`, `f(dynamic)`, `f(mod)`), and a
compound `mod(a, b)` is the compound whatever `mod` is: both depend on no
operator table. Everything else -- variables, operators, `:-`, `|`, `{...}`,
brackets after a space, symbol-char atoms (`f(-)`), `0'c`, comments inside a
clause, an escape `unescape` rejects, frames -- is declined. The token
patterns are Lark's own (grammar.lark) in Lark's order of priority, so the
token boundaries are the same; tests/lang/test_fact_reader.py checks both.
"""
from __future__ import annotations

import re
from typing import Any

from .terms import DOT, NIL, Atom, Struct
from .token_text import float_value, int_value, string_term, unescape

# Lark's token patterns (grammar.lark), repeated here verbatim.
QATOM_BODY = r"(?:\\x[0-9a-fA-F]+\\|\\[0-7]+\\|[^'\\\n]|\\[^x0-7\n]|\\x(?![0-9a-fA-F]+\\)|\\[0-7](?![0-7]*\\)|\\\n|'')*"
STRING_BODY = r'(?:\\x[0-9a-fA-F]+\\|\\[0-7]+\\|[^"\\\n]|\\[^x0-7\n]|\\x(?![0-9a-fA-F]+\\)|\\[0-7](?![0-7]*\\)|\\\n|"")*'
FLOAT = r"\d+\.\d+(?:[eE][+\-]?\d+)?(?:Inf|NaN)?|\d+[eE][+\-]?\d+"
INT_NO_CHAR = r"0x[0-9a-fA-F]+|0o[0-7]+|0b[01]+|\d+(?:_\d+)*"     # INT without its 0'c form
NAME = r"[a-z][A-Za-z0-9_]*"
END = r"\.(?=[\s%]|$)"
LAYOUT = r"[ \t\f\r\n]*"           # LAYOUT and _NL: what Lark skips inside a clause

# One alternative per token kind, each with exactly one group (its number is
# m.lastindex). At one position the alternatives that can match are those
# Lark tries there, in Lark's order (a functor before a name, a float before
# an integer, `[]` before `[`); alternatives that start with different
# characters exclude each other, so the commonest come first. Quoted text
# without escapes and plain integers and floats have alternatives of their
# own, tried first: they match exactly where the general pattern gives the
# same token, and need no unescape or conversion beyond int()/float().
_TOKEN = re.compile(
    LAYOUT + "(?:"
    r"(,)"                                  # 1
    r"|(\))"                                # 2
    r"|(\])"                                # 3
    rf"|({NAME})\("                         # 4 functor: NAME_F and its '('
    rf"|({NAME})"                           # 5 name
    r"|((?>-?\d+\.\d+(?:[eE][+\-]?\d+)?)(?![IN]))"  # 6 float without Inf/NaN, maybe negative
    rf"|(-?(?:{FLOAT}))"                    # 7 float, maybe negative
    r"|(-?(?:0x[0-9a-fA-F]+|0o[0-7]+|0b[01]+|\d+_\d+(?:_\d+)*))"  # 8 integer: base or groups
    r"|((?>-?\d+))"                         # 9 integer (INT's other forms; 0'c is declined)
    r"|'([^'\\\n]*)'\("                     # 10 quoted functor, no escapes
    r"|'([^'\\\n]*)'(?!')"                  # 11 quoted atom, no escapes
    rf"|'({QATOM_BODY})'\("                 # 12 quoted functor: QATOM_F and its '('
    rf"|'({QATOM_BODY})'"                   # 13 quoted atom
    r'|"([^"\\\n]*)"(?!")'                  # 14 string, no escapes
    rf'|"({STRING_BODY})"'                  # 15 string
    r"|(\[[ \t]*\])"                        # 16 []
    r"|(\[)"                                # 17 list start
    r"|(\{[ \t]*\})"                        # 18 {}
    rf"|({END})"                            # 19 end of clause
    ")")
(_COMMA, _RPAR, _RSQB, _FUN, _NAME, _SFLOAT, _FLOAT, _XINT, _INT, _SFUN, _SATOM, _QFUN, _QATOM,
 _SSTRING, _STRING, _NIL, _LIST, _CURLY, _END) = range(1, 20)
# A run of simple arguments -- names, plain numbers, quoted text without
# escapes, [] and {} -- each followed by a comma or by the bracket that
# closes, is read with one match and one findall instead of a match per
# token. Each is a token the general alternatives above would give (atomic
# groups: no backtracking into a shorter token), and what must follow it
# (layout, then ',', ')' or ']') rules out every longer reading.
_SIMPLE = (r"((?>[a-z][A-Za-z0-9_]*))|((?>-?\d+\.\d+(?:[eE][+\-]?\d+)?))|((?>-?\d+))"
           r"""|('[^'\\\n]*')|("[^"\\\n]*")|(\[[ \t]*\])|(\{[ \t]*\})""")
_RUNS: tuple[re.Pattern[str], re.Pattern[str]] | None = None


def simple_runs() -> tuple[re.Pattern[str], re.Pattern[str]]:
    """(the run of simple arguments, one of them), compiled the first time a
    compound is read: a start that reads atoms only (`recall query true`)
    imports this module in 2.1 ms instead of 2.8."""
    global _RUNS
    if _RUNS is None:
        _RUNS = (re.compile(rf"(?:{LAYOUT}(?:{_SIMPLE}){LAYOUT}(?:,|(?=[)\]])))+"),
                 re.compile(rf"{LAYOUT}(?:{_SIMPLE}){LAYOUT},?"))
    return _RUNS


_ATOMS = Atom._table        # the interned atoms: Atom(name) is _ATOMS.get(name) when there
_BIG = 3000                 # int() is quadratic above this many digits (lang/integers.py)

# Between clauses: layout and comments, as Lark's LAYOUT, _NL, LINE_COMMENT
# and BLOCK_COMMENT (an unclosed /* is left for Lark to report).
_BETWEEN = re.compile(r"(?:[ \t\f\r\n]+|%[^\n]*|/\*[\s\S]*?\*/)*")
_END_CANDIDATE = re.compile(END)
_EMPTY_CURLY = Atom("{}")


def skip_layout(text: str, pos: int) -> int:
    """The position after the layout and comments at `pos`."""
    return _BETWEEN.match(text, pos).end()


def next_end(text: str, pos: int) -> int | None:
    """The next '.' at or after `pos` that may end a clause (it may also be
    inside quoted text or a comment: the Lark path decides)."""
    m = _END_CANDIDATE.search(text, pos)
    return None if m is None else m.start()


def _number(text: str, kind: int) -> Any:
    """A number token's value as the Lark path computes it (a glued '-' negates)."""
    if kind == _INT and len(text) < _BIG:
        return int(text)
    if kind == _SFLOAT:
        return float(text)
    value = float_value if kind == _FLOAT else int_value
    if text[0] == "-":
        return -value(text[1:])
    return value(text)


def _quoted(m: re.Match, kind: int) -> str | None:
    """The text of a quoted token; None for an escape unescape rejects."""
    body = m.group(kind)
    if kind == _SFUN or kind == _SATOM or kind == _SSTRING:
        return body
    try:
        return unescape(body, '"' if kind == _STRING else "'")
    except ValueError:
        return None


def simple_values(found: list[tuple[str, ...]], double_quotes: str, out: list[Any]) -> None:
    """Append to `out` the terms of the simple arguments found (simple_runs()[1].findall)
    (one group set each: name, float, integer, quoted, string, [], {})."""
    atoms, append = _ATOMS, out.append
    for word, real, integer, quoted, string, nil, curly in found:
        if word:
            append(atoms.get(word) or Atom(word))
        elif integer:
            append(int(integer) if len(integer) < _BIG else _number(integer, _XINT))
        elif real:
            append(float(real))
        elif quoted:
            append(Atom(quoted[1:-1]))
        elif string:
            append(string_term(string[1:-1], double_quotes))
        elif nil:
            append(NIL)
        else:
            append(_EMPTY_CURLY)


def read_fact(text: str, pos: int, double_quotes: str) -> tuple[Any, int] | None:
    """The fact that starts at `pos` and the position after its '.', or None
    if it is not a clause this path is sure of (then nothing was consumed)."""
    match = _TOKEN.match
    atoms = _ATOMS
    m = match(text, pos)
    if m is None:
        return None
    kind = m.lastindex
    pos = m.end()
    if kind == _FUN:
        name: str | None = m.group(kind)
    elif kind == _SFUN or kind == _QFUN:
        name = _quoted(m, kind)
        if name is None:
            return None
    elif kind == _NAME or kind == _SATOM or kind == _QATOM:
        text_of = m.group(kind) if kind == _NAME else _quoted(m, kind)
        if text_of is None:
            return None
        m = match(text, pos)
        if m is None or m.lastindex != _END:
            return None
        return Atom(text_of), m.end()
    else:
        return None
    # `name` and `args` are the innermost open compound (or list, name None);
    # `stack` holds the ones around it.
    args: list[Any] = []
    stack: list[tuple[str | None, list[Any]]] = []
    runs, one = _RUNS or simple_runs()
    run, simple = runs.match, one.findall
    while True:
        r = run(text, pos)
        if r is not None:
            end = r.end()
            simple_values(simple(text, pos, end), double_quotes, args)
            pos = end
            if text[end - 1] == ",":
                continue
        else:
            m = match(text, pos)
            if m is None:
                return None
            kind = m.lastindex
            pos = m.end()
            if kind == _NAME:
                word = m.group(kind)
                value: Any = atoms.get(word) or Atom(word)
            elif kind == _SATOM or kind == _QATOM:
                word = _quoted(m, kind)
                if word is None:
                    return None
                value = Atom(word)
            elif _SFLOAT <= kind <= _INT:
                value = _number(m.group(kind), kind)
            elif kind == _FUN or kind == _SFUN or kind == _QFUN or kind == _LIST:
                stack.append((name, args))
                args = []
                if kind == _FUN:
                    name = m.group(kind)
                elif kind == _LIST:
                    name = None
                else:
                    name = _quoted(m, kind)
                    if name is None:
                        return None
                continue
            elif kind == _SSTRING or kind == _STRING:
                word = _quoted(m, kind)
                if word is None:
                    return None
                value = string_term(word, double_quotes)
            elif kind == _NIL:
                value = NIL
            elif kind == _CURLY:
                value = _EMPTY_CURLY
            else:
                return None
            args.append(value)
        # After an argument: a comma, or the brackets that close.
        while True:
            m = match(text, pos)
            if m is None:
                return None
            kind = m.lastindex
            pos = m.end()
            if kind == _COMMA:
                break
            if kind == _RPAR and name is not None:
                if name == "[|]" and len(args) == 2:
                    name = DOT      # SWI-Prolog 7's list constructor, as the Lark path reads it
                value = Struct(name, tuple(args))
            elif kind == _RSQB and name is None:
                value = NIL
                for item in reversed(args):
                    value = Struct(DOT, (item, value))
            else:
                return None
            if not stack:
                m = match(text, pos)
                if m is None or m.lastindex != _END:
                    return None
                return value, m.end()
            name, args = stack.pop()
            args.append(value)
