"""Atoms, strings and characters (ISO 8.16) and SWI-Prolog's string
predicates. Text arguments accept atoms, strings and numbers, as SWI-Prolog
does (docs/conformance.md); a compound where text is expected is a
type_error."""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from ..dispatch import LAST
from ..errors import PrologSyntaxError
from ..iso_errors import PrologThrow, domain_error, instantiation_error, representation_error, syntax_error, type_error
from ..terms import NIL, Atom, PString, Struct, Var, deref, list_items, mklist
from ..textutil import chars, codes, parse_number, text_of
from ..writer import Writer
from .checks import (
    MAX_CODE,
    bound,
    chars_list,
    list_or_partial,
    proper_list,
    text_arg,
    var_or,
    var_or_nonneg_int,
)
from .registry import Registry

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("atoms")


def _var_or_text(t: Any, kind: str = "atom") -> Any:
    """`t` dereferenced: unbound or atomic text, else type_error(kind, t)."""
    return var_or(t, kind, (Atom, PString, int, float))


# ---------------------------------------------------------------------------
# ISO atom processing.

@BUILTINS.det("atom_length", 2)
def bi_atom_length(e: Machine, a: tuple) -> bool:
    text = text_arg(a[0])
    n = var_or_nonneg_int(a[1])
    return e.unify(n, len(text))


@BUILTINS.det("string_length", 2)
def bi_string_length(e: Machine, a: tuple) -> bool:
    text = text_of(a[0], "string")
    n = var_or_nonneg_int(a[1])
    return e.unify(n, len(text))


@BUILTINS.nondet("atom_concat", 3)
def bi_atom_concat(e: Machine, a: tuple) -> Iterator[bool]:
    yield from _concat(e, a, Atom)


@BUILTINS.nondet("string_concat", 3)
def bi_string_concat(e: Machine, a: tuple) -> Iterator[bool]:
    yield from _concat(e, a, PString)


def _concat(e: Machine, a: tuple, make: Any) -> Iterator[bool]:
    x, y = _var_or_text(a[0], "atomic"), _var_or_text(a[1], "atomic")
    whole = _var_or_text(a[2], "atomic")
    if type(x) is not Var and type(y) is not Var:
        if e.unify(whole, make(text_arg(x) + text_arg(y))):
            yield LAST
        return
    if type(whole) is Var:
        raise instantiation_error()
    text = text_arg(whole)
    for i in range(len(text) + 1):
        mark = len(e.trail)
        if e.unify(x, make(text[:i])) and e.unify(y, make(text[i:])):
            yield True
        e.undo_to(mark)


@BUILTINS.nondet("sub_atom", 5)
def bi_sub_atom(e: Machine, a: tuple) -> Iterator[bool]:
    yield from _sub_text(e, a, Atom)


@BUILTINS.nondet("sub_string", 5)
def bi_sub_string(e: Machine, a: tuple) -> Iterator[bool]:
    yield from _sub_text(e, a, PString)


def _sub_text(e: Machine, a: tuple, make: Any) -> Iterator[bool]:
    text = text_arg(a[0])
    b, length, after = (var_or_nonneg_int(t) for t in a[1:4])
    sub = _var_or_text(a[4], "atom" if make is Atom else "string")
    n = len(text)
    if type(sub) is not Var:
        s = text_arg(sub)
        start = text.find(s)
        while start != -1:
            mark = len(e.trail)
            if e.unify(b, start) and e.unify(length, len(s)) and e.unify(after, n - start - len(s)):
                yield True
            e.undo_to(mark)
            start = text.find(s, start + 1)
        return
    if type(b) is int and type(length) is int:
        spans: Any = [(b, length)]
    elif type(b) is int and type(after) is int:
        spans = [(b, n - b - after)]
    elif type(length) is int and type(after) is int:
        spans = [(n - length - after, length)]
    elif type(b) is int:
        spans = ((b, k) for k in range(0, n - b + 1))
    elif type(length) is int:
        spans = ((i, length) for i in range(0, n - length + 1))
    elif type(after) is int:
        spans = ((i, n - after - i) for i in range(0, n - after + 1))
    else:
        spans = ((i, k) for i in range(n + 1) for k in range(n - i + 1))
    for start, size in spans:
        if start < 0 or size < 0 or start + size > n:
            continue
        mark = len(e.trail)
        if e.unify(b, start) and e.unify(length, size) and \
                e.unify(after, n - start - size) and e.unify(sub, make(text[start:start + size])):
            yield True
        e.undo_to(mark)


def _text_to_list(e: Machine, a: tuple, kind: str, make: Any, to_items: Any) -> bool:
    """atom_chars/atom_codes and their string twins: text -> list when the
    first argument is bound, list -> text otherwise."""
    t = deref(a[0])
    if type(t) is not Var:
        text = text_arg(t, "atom" if make is Atom else "string")
        list_or_partial(a[1])
        return e.unify(a[1], to_items(text))
    text = chars_list(a[1], kind)
    if text is None:
        raise instantiation_error()
    return e.unify(t, make(text))


@BUILTINS.det("atom_chars", 2)
def bi_atom_chars(e: Machine, a: tuple) -> bool:
    return _text_to_list(e, a, "character", Atom, chars)


@BUILTINS.det("atom_codes", 2)
def bi_atom_codes(e: Machine, a: tuple) -> bool:
    return _text_to_list(e, a, "code", Atom, codes)


@BUILTINS.det("string_chars", 2)
def bi_string_chars(e: Machine, a: tuple) -> bool:
    return _text_to_list(e, a, "character", PString, chars)


@BUILTINS.det("string_codes", 2)
def bi_string_codes(e: Machine, a: tuple) -> bool:
    return _text_to_list(e, a, "code", PString, codes)


@BUILTINS.det("char_code", 2)
def bi_char_code(e: Machine, a: tuple) -> bool:
    c = deref(a[0])
    code = var_or(a[1], "integer", (int,))
    if type(c) is not Var:
        if type(c) is not Atom or len(c.name) != 1:
            raise type_error("character", c)
        return e.unify(code, ord(c.name))
    if type(code) is Var:
        raise instantiation_error()
    if not 0 <= code <= MAX_CODE:
        raise representation_error("character_code")
    return e.unify(c, Atom(chr(code)))


def _number_to_list(e: Machine, a: tuple, kind: str, to_items: Any) -> bool:
    """number_chars/number_codes: a ground list is parsed (and must be a
    number's text); otherwise the number is written."""
    n = var_or(a[0], "number", (int, float))
    t = deref(a[1])
    if type(t) is not Var:
        text = chars_list(t, kind)
        if text is not None:
            return e.unify(n, number_from(text))
    list_or_partial(t)
    if type(n) is Var:
        raise instantiation_error()
    return e.unify(t, to_items(text_arg(n)))


def number_from(text: str) -> int | float:
    """The number `text` spells (leading layout allowed), else
    syntax_error(illegal_number)."""
    value = parse_number(text)
    if value is None:
        raise syntax_error("illegal_number")
    return value


@BUILTINS.det("number_chars", 2)
def bi_number_chars(e: Machine, a: tuple) -> bool:
    return _number_to_list(e, a, "character", chars)


@BUILTINS.det("number_codes", 2)
def bi_number_codes(e: Machine, a: tuple) -> bool:
    return _number_to_list(e, a, "code", codes)


# ---------------------------------------------------------------------------
# SWI-Prolog's text conversions.

@BUILTINS.det("atom_number", 2)
def bi_atom_number(e: Machine, a: tuple) -> bool:
    t = _var_or_text(a[0])
    if type(t) is Var:
        n = bound(a[1])
        if type(n) not in (int, float):
            raise type_error("number", n)
        return e.unify(t, Atom(text_arg(n)))
    value = parse_number(text_arg(t))
    return value is not None and e.unify(a[1], value)


@BUILTINS.det("number_string", 2)
def bi_number_string(e: Machine, a: tuple) -> bool:
    s = deref(a[1])
    if type(s) is not Var:
        value = parse_number(text_of(s, "string"))
        return value is not None and e.unify(a[0], value)
    n = bound(a[0])
    if type(n) not in (int, float):
        raise type_error("number", n)
    return e.unify(s, PString(text_arg(n)))


@BUILTINS.det("atom_string", 2)
def bi_atom_string(e: Machine, a: tuple) -> bool:
    t = deref(a[0])
    if type(t) is not Var:
        return e.unify(a[1], PString(text_of(t)))
    return e.unify(t, Atom(text_of(bound(a[1]), "string")))


@BUILTINS.det("string_to_atom", 2)
def bi_string_to_atom(e: Machine, a: tuple) -> bool:
    s = deref(a[0])
    if type(s) is not Var:
        return e.unify(a[1], Atom(text_of(s, "string")))
    return e.unify(s, PString(text_of(bound(a[1]))))


@BUILTINS.det("string_code", 3)
def bi_string_code(e: Machine, a: tuple) -> bool:
    i = bound(a[0])
    if type(i) is not int:
        raise type_error("integer", i)
    text = text_of(a[1], "string")
    return 1 <= i <= len(text) and e.unify(a[2], ord(text[i - 1]))


@BUILTINS.det("string_lower", 2)
def bi_string_lower(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], PString(text_of(a[0], "string").lower()))


@BUILTINS.det("string_upper", 2)
def bi_string_upper(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], PString(text_of(a[0], "string").upper()))


@BUILTINS.det("upcase_atom", 2)
def bi_upcase_atom(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], Atom(text_of(a[0]).upper()))


@BUILTINS.det("downcase_atom", 2)
def bi_downcase_atom(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], Atom(text_of(a[0]).lower()))


@BUILTINS.det("split_string", 4)
def bi_split_string(e: Machine, a: tuple) -> bool:
    text, seps, pad = text_of(a[0], "string"), text_of(a[1], "string"), text_of(a[2], "string")
    if seps:
        parts, cur = [], []
        for ch in text:
            if ch in seps:
                parts.append("".join(cur))
                cur = []
            else:
                cur.append(ch)
        parts.append("".join(cur))
    else:
        parts = [text]
    return e.unify(a[3], mklist([PString(p.strip(pad) if pad else p) for p in parts]))


@BUILTINS.det("atomic_list_concat", 2)
def bi_atomic_list_concat(e: Machine, a: tuple) -> bool:
    return e.unify(a[1], Atom("".join(text_arg(x, "atomic") for x in proper_list(a[0]))))


@BUILTINS.det("atomic_list_concat", 3)
def bi_atomic_list_concat_sep(e: Machine, a: tuple) -> bool:
    sep = text_arg(a[1], "atomic")
    items, tail = list_items(a[0])
    if tail is NIL and all(type(deref(x)) is not Var for x in items):
        return e.unify(a[2], Atom(sep.join(text_arg(x, "atomic") for x in items)))
    if type(tail) is not Var and tail is not NIL:
        raise type_error("list", deref(a[0]))
    if not sep:
        raise domain_error("non_empty_atom", deref(a[1]))
    whole = deref(a[2])
    if type(whole) is Var:
        raise instantiation_error()
    return e.unify(a[0], mklist([Atom(p) for p in text_arg(whole, "atomic").split(sep)]))


_CHAR_TYPES = {
    "alpha": lambda ch: ch.isalnum() or ch == "_", "alnum": str.isalnum,
    "digit": str.isdigit, "space": str.isspace, "white": lambda ch: ch in " \t",
    "upper": str.isupper, "lower": str.islower,
    "punct": lambda ch: not ch.isalnum() and ch.isprintable() and not ch.isspace(),
    "csym": lambda ch: ch.isalnum() or ch == "_", "csymf": lambda ch: ch.isalpha() or ch == "_",
    "graph": lambda ch: ch.isprintable() and not ch.isspace(), "end_of_line": lambda ch: ch in "\n\r",
}


@BUILTINS.det("char_type", 2)
def bi_char_type(e: Machine, a: tuple) -> bool:
    c = text_of(a[0])
    kind = bound(a[1])
    if type(kind) is Atom:
        fn = _CHAR_TYPES.get(kind.name)
        if fn is None:
            raise domain_error("char_type", kind)
        return bool(c) and fn(c)
    if type(kind) is Struct and kind.name == "digit" and len(kind.args) == 1:
        return c.isdigit() and c.isascii() and e.unify(kind.args[0], int(c))
    if type(kind) is Struct and kind.name in ("to_lower", "to_upper") and len(kind.args) == 1:
        # SWI-Prolog: to_lower(U) holds when Char is the lower case of U, so
        # U is Char's upper case (and the other way round for to_upper).
        return e.unify(kind.args[0], Atom(c.upper() if kind.name == "to_lower" else c.lower()))
    if type(kind) is Struct and kind.name in ("upper", "lower") and len(kind.args) == 1:
        other = c.lower() if kind.name == "upper" else c.upper()
        test = str.isupper if kind.name == "upper" else str.islower
        return test(c) and e.unify(kind.args[0], Atom(other))
    raise domain_error("char_type", kind)


# ---------------------------------------------------------------------------
# Terms as text.

def parse(e: Machine, text: str) -> tuple[Any, dict[str, Var]]:
    """One term read from text; a syntax error is the ISO syntax_error term."""
    from ..reader import read_term
    try:
        return read_term(text, ops=e.ops, flags=e.flags)
    except PrologSyntaxError as exc:
        raise PrologThrow(Struct("error", (Struct("syntax_error", (Atom(exc.message),)),
                                           Struct("string", (PString(text), exc.column))))) from None


def _term_to_text(e: Machine, a: tuple, make: Any) -> bool:
    t = deref(a[0])
    if type(t) is not Var:
        return e.unify(a[1], make(Writer(True, e.ops).text(t)))
    term, _ = parse(e, text_of(bound(a[1])))
    return e.unify(t, term)


@BUILTINS.det("term_to_atom", 2)
def bi_term_to_atom(e: Machine, a: tuple) -> bool:
    return _term_to_text(e, a, Atom)


@BUILTINS.det("term_string", 2)
def bi_term_string(e: Machine, a: tuple) -> bool:
    return _term_to_text(e, a, PString)


@BUILTINS.det("atom_to_term", 3)
def bi_atom_to_term(e: Machine, a: tuple) -> bool:
    term, names = parse(e, text_of(bound(a[0])))
    bindings = mklist([Struct("=", (Atom(k), v)) for k, v in names.items() if k != "_"])
    return e.unify(a[1], term) and e.unify(a[2], bindings)
