"""Conversions between terms and text shared by the builtins."""
from __future__ import annotations

from typing import Any

from .iso_errors import instantiation_error, representation_error, type_error
from .terms import NIL, Atom, PString, Struct, Var, deref, list_items, mklist
from .writer import format_float


def text_of(t: Any, what: str = "atom") -> str:
    """The text of an atom, string, number, code list or char list."""
    t = deref(t)
    tt = type(t)
    if tt is Atom:
        return t.name
    if tt is PString:
        return t.value
    if tt is int:
        return str(t)
    if tt is float:
        return format_float(t)
    if tt is Var:
        raise instantiation_error()
    if tt is Struct:
        items, tail = list_items(t)
        if tail is NIL:
            out = []
            for x in items:
                x = deref(x)
                if type(x) is int:
                    if not 0 <= x <= 0x10FFFF:
                        raise representation_error("character_code")
                    out.append(chr(x))
                elif type(x) is Atom and len(x.name) == 1:
                    out.append(x.name)
                elif type(x) is Var:
                    raise instantiation_error()
                else:
                    raise type_error(what, t)
            return "".join(out)
    raise type_error(what, t)




def parse_number(text: str) -> int | float | None:
    """A number from text with Prolog syntax (used by atom_number/2 and friends)."""
    from .errors import PrologSyntaxError
    from .reader import read_term
    stripped = text.lstrip()    # leading layout is allowed, trailing is not (as SWI)
    if not stripped or stripped != stripped.rstrip():
        return None
    try:
        term, _ = read_term(stripped)
    except PrologSyntaxError:
        return None
    term = deref(term)
    if type(term) in (int, float):
        return term
    if type(term) is Struct and term.name in ("-", "+") and len(term.args) == 1 \
            and type(deref(term.args[0])) in (int, float):
        v = deref(term.args[0])
        return -v if term.name == "-" else v
    return None




def codes(text: str) -> Any:
    return mklist([ord(c) for c in text])


def chars(text: str) -> Any:
    return mklist([Atom(c) for c in text])
