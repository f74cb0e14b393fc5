"""Human-readable text for ISO error terms, worded as SWI-Prolog words them."""
from __future__ import annotations

from typing import Any

from .terms import Atom, PString, Struct, Var, deref
from .writer import writeq


def _kind(t: Any) -> str:
    t = deref(t)
    if type(t) is int:
        return "an integer"
    if type(t) is float:
        return "a float"
    if type(t) is Atom:
        return "an atom"
    if type(t) is PString:
        return "a string"
    if type(t) is Var:
        return "a var"
    if type(t) is Struct and t.name == "." and len(t.args) == 2:
        return "a list"
    return "a compound"


def describe(term: Any) -> str:
    term = deref(term)
    if not (type(term) is Struct and term.name == "error" and len(term.args) == 2):
        return f"Unhandled exception: Unknown message: {writeq(term)}"
    formal, context = deref(term.args[0]), deref(term.args[1])
    where = ""
    if type(context) is Struct and context.name == "context" and len(context.args) == 2:
        pred = deref(context.args[0])
        if type(pred) is not Var:
            where = f"{writeq(pred)}: "
        msg = deref(context.args[1])
        if type(msg) is not Var:
            extra = msg.value if type(msg) is PString else writeq(msg)
            where += ""
        else:
            extra = ""
    else:
        extra = ""
    name = formal.name if type(formal) in (Atom, Struct) else ""
    args = formal.args if type(formal) is Struct else ()
    if name == "instantiation_error":
        text = "Arguments are not sufficiently instantiated"
    elif name == "existence_error" and len(args) == 2:
        kind = deref(args[0])
        if type(kind) is Atom and kind.name == "procedure":
            text = f"Unknown procedure: {writeq(args[1])}"
        else:
            text = f"{writeq(kind)} `{writeq(args[1])}' does not exist"
    elif name == "type_error" and len(args) == 2:
        text = f"Type error: `{writeq(args[0])}' expected, found `{writeq(args[1])}' ({_kind(args[1])})"
    elif name == "domain_error" and len(args) == 2:
        text = f"Domain error: `{writeq(args[0])}' expected, found `{writeq(args[1])}'"
    elif name == "evaluation_error" and len(args) == 1:
        text = f"Arithmetic: evaluation error: {writeq(args[0])}"
    elif name == "representation_error" and len(args) == 1:
        text = f"Cannot represent due to `{writeq(args[0])}'"
    elif name == "permission_error" and len(args) == 3:
        text = f"No permission to {writeq(args[0])} {writeq(args[1])} `{writeq(args[2])}'"
    elif name == "resource_error" and len(args) == 1:
        text = f"Not enough resources: {writeq(args[0])}"
    elif name == "syntax_error" and len(args) == 1:
        text = f"Syntax error: {writeq(args[0]) if type(deref(args[0])) is not PString else deref(args[0]).value}"
    elif name == "system_error" and len(args) == 1:
        text = f"internal error: {deref(args[0]).name if type(deref(args[0])) is Atom else writeq(args[0])}"
    elif name == "uninstantiation_error" and len(args) == 1:
        text = f"Cannot unify {writeq(args[0])} with a term: it must be unbound"
    elif name == "recall_error" and len(args) == 1:
        # raised by the kb's commands: the message is already for people
        text = deref(args[0]).value if type(deref(args[0])) is PString else writeq(args[0])
    elif name == "format" and len(args) == 1:
        text = f"Format error: {deref(args[0]).value if type(deref(args[0])) is PString else writeq(args[0])}"
    else:
        text = f"Unknown error term: {writeq(formal)}"
    if extra:
        text += f" ({extra})"
    return where + text
