"""Argument checks shared by the builtins, raising the ISO error each
argument position calls for (ISO 13211-1, 7.12): an unbound argument that
must be bound is an instantiation_error, a wrong type a type_error with the
culprit, a value out of range a domain_error."""
from __future__ import annotations

from typing import Any

from ..dispatch import non_callable_part
from ..iso_errors import domain_error, instantiation_error, representation_error, type_error
from ..terms import NIL, Atom, PString, Struct, Var, deref, list_items

MAX_CODE = 0x10FFFF

def bound(t: Any) -> Any:
    """`t` dereferenced; an instantiation_error when it is unbound."""
    t = deref(t)
    if type(t) is Var:
        raise instantiation_error()
    return t


def typed_arg(t: Any, kind: str, types: tuple) -> Any:
    """A builtin's argument, dereferenced and checked: instantiation_error
    when unbound, type_error(kind, t) when not of one of `types`."""
    t = deref(t)
    if type(t) is Var:
        raise instantiation_error()
    if type(t) not in types:
        raise type_error(kind, t)
    return t


def int_arg(t: Any) -> int:
    return typed_arg(t, "integer", (int,))




def atom_arg(t: Any) -> Atom:
    return typed_arg(t, "atom", (Atom,))


def callable_arg(t: Any) -> Any:
    return typed_arg(t, "callable", (Atom, Struct))




def var_or(t: Any, kind: str, types: tuple) -> Any:
    """`t` dereferenced; unbound or of one of `types`, else type_error(kind, t)."""
    t = deref(t)
    if type(t) is not Var and type(t) not in types:
        raise type_error(kind, t)
    return t


def var_or_nonneg_int(t: Any) -> Any:
    t = var_or(t, "integer", (int,))
    if type(t) is int and t < 0:
        raise domain_error("not_less_than_zero", t)
    return t


def proper_list(t: Any) -> list[Any]:
    """The elements of a proper list; instantiation_error for a partial list,
    type_error(list, t) for anything else."""
    items, tail = list_items(t)
    if tail is NIL:
        return items
    if type(tail) is Var:
        raise instantiation_error()
    raise type_error("list", t)


def list_or_partial(t: Any) -> tuple[list[Any], Any]:
    """A list or partial list (tail unbound or []), else type_error(list, t)."""
    items, tail = list_items(t)
    if tail is not NIL and type(tail) is not Var:
        raise type_error("list", t)
    return items, tail






def text_arg(t: Any, kind: str = "atom") -> str:
    """The text of an atomic argument (atom, string, number); lists are not
    text here. type_error(kind, t) for a compound."""
    t = bound(t)
    tt = type(t)
    if tt is Atom:
        return t.name
    if tt is PString:
        return t.value
    if tt is int or tt is float:
        from ..writer import format_number
        return format_number(t)
    raise type_error(kind, t)


def chars_list(t: Any, kind: str) -> str | None:
    """The text of a list of characters (kind "character") or codes (kind
    "code"): None when the list is partial or has an unbound element, so a
    caller can try the other direction; errors for everything else. A
    string is its text (SWI-Prolog: "abc" where codes are expected)."""
    t = deref(t)
    if type(t) is PString:
        return t.value
    items, tail = list_items(t)
    if type(tail) is Var:
        return None
    if tail is not NIL:
        raise type_error("list", t)
    out = []
    for x in items:
        x = deref(x)
        if type(x) is Var:
            return None
        if kind == "character":
            if type(x) is not Atom or len(x.name) != 1:
                raise type_error("character", x)
            out.append(x.name)
        else:
            if type(x) is not int or not 0 <= x <= MAX_CODE:
                raise representation_error("character_code")
            out.append(chr(x))
    return "".join(out)


def pred_indicator(t: Any, allow_vars: bool = False) -> tuple[Any, Any]:
    """Name/Arity checked as ISO's predicate indicator: (name atom, arity)
    or, with `allow_vars`, either part unbound (for current_predicate/1)."""
    t = deref(t)
    if type(t) is Var:
        if allow_vars:
            return t, t
        raise instantiation_error()
    if not (type(t) is Struct and t.name == "/" and len(t.args) == 2):
        raise type_error("predicate_indicator", t)
    name, arity = deref(t.args[0]), deref(t.args[1])
    if not allow_vars and (type(name) is Var or type(arity) is Var):
        raise instantiation_error()
    if type(name) is not Var and type(name) is not Atom:
        raise type_error("predicate_indicator", t) if allow_vars else type_error("atom", name)
    if type(arity) is not Var:
        if type(arity) is not int:
            raise type_error("predicate_indicator", t) if allow_vars else type_error("integer", arity)
        if arity < 0:
            raise type_error("predicate_indicator", t) if allow_vars else domain_error("not_less_than_zero", arity)
    return name, arity


def pred_key(t: Any) -> tuple[str, int]:
    """Name/Arity as a table key (instantiated, checked)."""
    name, arity = pred_indicator(t)
    return (name.name, arity)


def clause_parts(term: Any) -> tuple[Any, Any]:
    """A clause as (head, body): `H :- B` or a fact; the head is checked
    callable, the body's goals callable (ISO 8.9.1.3)."""
    term = bound(term)
    if type(term) is Struct and term.name == ":-" and len(term.args) == 2:
        head, body = bound(term.args[0]), deref(term.args[1])
    else:
        head, body = term, Atom("true")
    if type(head) not in (Atom, Struct):
        raise type_error("callable", head)
    culprit = non_callable_part(body)
    if culprit is not None:
        raise type_error("callable", culprit)
    return head, body


