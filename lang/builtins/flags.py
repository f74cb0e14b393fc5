"""Prolog flags (ISO 7.11, 8.17), operators (8.14.3, 8.14.4) and global
variables.

`engine.flags` holds the changeable flags as Python values (atoms as str),
which the reader consults (double_quotes) and the engine (unknown); the
read-only ones are computed here."""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from ..dispatch import LAST
from ..iso_errors import domain_error, existence_error, permission_error, representation_error, type_error
from ..memory import memory_limit, set_memory_limit
from ..operators import INFIX_TYPES, POSTFIX_TYPES, PREFIX_TYPES
from ..terms import NIL, Atom, Struct, Var, copy_term, deref, resolve
from .checks import atom_arg, bound, int_arg, proper_list, var_or
from .registry import Registry

if TYPE_CHECKING:
    from ..machine import Machine

BUILTINS = Registry("flags")

# Changeable flags and the values each accepts.
CHANGEABLE: dict[str, tuple[str, ...]] = {
    "double_quotes": ("codes", "chars", "atom", "string"),
    "unknown": ("error", "fail", "warning"),
    "debug": ("true", "false"),
    "char_conversion": ("true", "false"),
    "occurs_check": ("false", "true", "error"),
    "toplevel_print_anon": ("true", "false"),      # the top level shows _X bindings
}

READ_ONLY: dict[str, Any] = {
    "bounded": Atom("false"),
    "max_integer": 9223372036854775807,     # SWI-Prolog's tagged limits; integers are unbounded
    "min_integer": -9223372036854775808,
    "integer_rounding_function": Atom("toward_zero"),
    "max_arity": Atom("unbounded"),
    "iso": Atom("false"),
}

# The memory budget (lang/memory.py), in bytes, as SWI-Prolog's stack_limit.
KNOWN = (*READ_ONLY, *CHANGEABLE, "stack_limit")

DEFAULTS = {"debug": "false", "char_conversion": "false", "occurs_check": "false",
            "toplevel_print_anon": "false"}


def _flag_value(e: Machine, name: str) -> Any:
    if name in READ_ONLY:
        return READ_ONLY[name]
    if name == "stack_limit":
        return memory_limit()
    value = e.flags.get(name, DEFAULTS.get(name))
    return Atom(value) if isinstance(value, str) else value


@BUILTINS.det("set_prolog_flag", 2)
def bi_set_prolog_flag(e: Machine, a: tuple) -> bool:
    flag = bound(a[0])
    value = bound(a[1])
    if type(flag) is not Atom:
        raise type_error("atom", flag)
    name = flag.name
    if name in READ_ONLY:
        raise permission_error("modify", "flag", flag)
    if name == "stack_limit":
        if type(value) is not int or value <= 0:
            raise domain_error("flag_value", Struct("+", (flag, value)))
        set_memory_limit(value)
        return True
    allowed = CHANGEABLE.get(name)
    if allowed is None:
        if name not in e.flags:
            raise domain_error("prolog_flag", flag)
        e.flags[name] = value.name if type(value) is Atom else resolve(value)
        return True
    if type(value) is not Atom or value.name not in allowed:
        raise domain_error("flag_value", Struct("+", (flag, value)))
    e.flags[name] = value.name
    return True


@BUILTINS.det("create_prolog_flag", 3)
def bi_create_prolog_flag(e: Machine, a: tuple) -> bool:
    """SWI-Prolog's create_prolog_flag(Name, Value, Options): a new flag."""
    flag = atom_arg(a[0])
    value = bound(a[1])
    proper_list(a[2])
    if flag.name in KNOWN:
        raise permission_error("create", "flag", flag)
    e.flags[flag.name] = value.name if type(value) is Atom else resolve(value)
    return True


@BUILTINS.nondet("current_prolog_flag", 2)
def bi_current_prolog_flag(e: Machine, a: tuple) -> Iterator[bool]:
    flag = var_or(a[0], "atom", (Atom,))
    if type(flag) is Atom:
        known = flag.name in KNOWN or flag.name in e.flags
        if known and e.unify(a[1], _flag_value(e, flag.name)):
            yield LAST
        return
    names = list(dict.fromkeys([*KNOWN, *e.flags]))
    for name in names:
        mark = len(e.trail)
        if e.unify(flag, Atom(name)) and e.unify(a[1], _flag_value(e, name)):
            yield True
        e.undo_to(mark)


# ---------------------------------------------------------------------------
# Operators.

_SPECIFIERS = PREFIX_TYPES + INFIX_TYPES + POSTFIX_TYPES


@BUILTINS.det("op", 3)
def bi_op(e: Machine, a: tuple) -> bool:
    priority = int_arg(a[0])
    kind = atom_arg(a[1])
    if not 0 <= priority <= 1200:
        raise domain_error("operator_priority", priority)
    if kind.name not in _SPECIFIERS:
        raise domain_error("operator_specifier", kind)
    spec = bound(a[2])
    if type(spec) is Atom and spec is not NIL:
        names = [spec]
    elif type(spec) is Struct and spec.name == "." and len(spec.args) == 2 or spec is NIL:
        names = proper_list(spec)
    else:
        raise type_error("list", spec)
    checked = []
    for n in names:
        n = bound(n)
        if type(n) is not Atom:
            raise type_error("atom", n)
        _check_op_name(e, priority, kind.name, n)
        checked.append(n.name)
    for name in checked:
        e.ops.add(priority, kind.name, name)
    return True


def _check_op_name(e: Machine, priority: int, kind: str, name: Atom) -> None:
    """ISO 8.14.3.3: `,` cannot be changed; `|` only as an infix operator of
    priority 1001 or more; `[]`, `{}` are not operators; an operator cannot be
    both infix and postfix."""
    text = name.name
    if text == ",":
        raise permission_error("modify", "operator", name)
    if text in ("[]", "{}"):
        raise permission_error("create", "operator", name)
    if text == "|" and (kind not in INFIX_TYPES or 0 < priority < 1001):
        raise permission_error("create", "operator", name)
    if priority and kind in INFIX_TYPES and text in e.ops.postfix:
        raise permission_error("create", "operator", name)
    if priority and kind in POSTFIX_TYPES and text in e.ops.infix:
        raise permission_error("create", "operator", name)


@BUILTINS.nondet("current_op", 3)
def bi_current_op(e: Machine, a: tuple) -> Iterator[bool]:
    p = var_or(a[0], "integer", (int,))
    if type(p) is int and not 0 <= p <= 1200:
        raise domain_error("operator_priority", p)
    kind = var_or(a[1], "atom", (Atom,))
    if type(kind) is Atom and kind.name not in _SPECIFIERS:
        raise domain_error("operator_specifier", kind)
    name = var_or(a[2], "atom", (Atom,))
    for priority, k, n in e.ops.all_ops():
        mark = len(e.trail)
        if e.unify(name, Atom(n)) and e.unify(kind, Atom(k)) and e.unify(p, priority):
            yield True
        e.undo_to(mark)


# ---------------------------------------------------------------------------
# Global variables.

def _key(t: Any) -> str:
    t = bound(t)
    if type(t) is not Atom:
        raise type_error("atom", t)
    return t.name


@BUILTINS.det("nb_setval", 2)
def bi_nb_setval(e: Machine, a: tuple) -> bool:
    e.globals[_key(a[0])] = resolve(copy_term(a[1]))
    return True


@BUILTINS.det("b_setval", 2)
def bi_b_setval(e: Machine, a: tuple) -> bool:
    key = _key(a[0])
    old = e.globals.get(key)
    e.globals[key] = a[1]
    e.trail.append(lambda: e.globals.__setitem__(key, old) if old is not None else e.globals.pop(key, None))
    return True


@BUILTINS.det("nb_getval", 2)
def bi_nb_getval(e: Machine, a: tuple) -> bool:
    key = _key(a[0])
    if key not in e.globals:
        raise existence_error("variable", Atom(key))
    return e.unify(a[1], e.globals[key])


BUILTINS.alias("b_getval", 2, ("nb_getval", 2))


# ---------------------------------------------------------------------------
# Character conversion (ISO 8.14.5, 8.14.6): the table is kept; the reader
# applies none of it (the char_conversion flag is false, as in SWI-Prolog).

def _conversion_char(t: Any) -> str:
    t = bound(t)
    if type(t) is not Atom or len(t.name) != 1:
        raise representation_error("character")
    return t.name


@BUILTINS.det("char_conversion", 2)
def bi_char_conversion(e: Machine, a: tuple) -> bool:
    table = e.globals.setdefault("$char_conversion", {})
    source, target = _conversion_char(a[0]), _conversion_char(a[1])
    if source == target:
        table.pop(source, None)
    else:
        table[source] = target
    return True


@BUILTINS.nondet("current_char_conversion", 2)
def bi_current_char_conversion(e: Machine, a: tuple) -> Iterator[bool]:
    for t in a:
        t = deref(t)
        if type(t) is not Var and (type(t) is not Atom or len(t.name) != 1):
            raise representation_error("character")
    for source, target in sorted(e.globals.get("$char_conversion", {}).items()):
        mark = len(e.trail)
        if e.unify(a[0], Atom(source)) and e.unify(a[1], Atom(target)):
            yield True
        e.undo_to(mark)
