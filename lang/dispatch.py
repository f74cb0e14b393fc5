"""How a call is dispatched: the vocabulary the machine and its builtins share.

A predicate key maps to an entry of one of the `K_*` kinds in the engine's
table; the control constructs (`,`, `;`, `->`, call/N, catch/3, ...) are
dispatched inline by their `C_*` code; a nondeterministic builtin yields
`LAST` for a solution that leaves no choicepoint. These live below the
machine so that the builtins can name them without importing it.
"""
from __future__ import annotations

from typing import Any

from .terms import Atom, Struct, Var, deref

# The kinds of table entry.
K_USER, K_DET, K_NONDET, K_CONTROL, K_FLUENT = range(5)

LAST = "last"          # a nondeterministic builtin yields this for its last solution

# Control constructs, dispatched inline by code.
C_TRUE, C_FAIL, C_CONJ, C_CUT, C_OR, C_ITE, C_SOFT, C_NOT, C_CALL, C_FINDALL, \
    C_CATCH, C_THROW, C_FORALL, C_ONCE, C_IGNORE, C_FINDALL4 = range(16)

CONTROL: dict[tuple[str, int], int] = {
    ("true", 0): C_TRUE, ("otherwise", 0): C_TRUE,
    ("fail", 0): C_FAIL, ("false", 0): C_FAIL,
    (",", 2): C_CONJ, ("!", 0): C_CUT, (";", 2): C_OR, ("|", 2): C_OR,
    ("->", 2): C_ITE, ("*->", 2): C_SOFT,
    ("\\+", 1): C_NOT, ("not", 1): C_NOT,
    ("findall", 3): C_FINDALL, ("findall", 4): C_FINDALL4,
    ("catch", 3): C_CATCH, ("throw", 1): C_THROW,
    ("forall", 2): C_FORALL, ("once", 1): C_ONCE, ("ignore", 1): C_IGNORE,
}
for _n in range(1, 9):
    CONTROL[("call", _n)] = C_CALL

BODY_CONTROL = frozenset((",", ";", "->", "*->", "|"))


def non_callable_part(body: Any) -> Any:
    """The first goal of `body`'s control structure (`,` `;` `->` `*->`)
    that is neither a variable nor callable, or None. Each compound is
    looked at once, so a cyclic body is walked in finite time."""
    seen: set[int] = set()
    stack = [body]
    while stack:
        g = deref(stack.pop())
        if type(g) is Struct and g.name in BODY_CONTROL and len(g.args) == 2:
            if id(g) not in seen:
                seen.add(id(g))
                stack.append(g.args[1])
                stack.append(g.args[0])
        elif type(g) is not Var and type(g) not in (Atom, Struct):
            return g
    return None
