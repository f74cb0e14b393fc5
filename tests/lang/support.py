"""Helpers shared by the language tests."""
from __future__ import annotations

from typing import Any

from recall.lang.terms import Struct, Var, deref


def variant(a: Any, b: Any) -> bool:
    """Equal up to a consistent renaming of variables."""
    left: dict[int, int] = {}
    right: dict[int, int] = {}
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        x, y = deref(x), deref(y)
        if type(x) is Var or type(y) is Var:
            if type(x) is not Var or type(y) is not Var:
                return False
            if left.setdefault(id(x), id(y)) != id(y) or right.setdefault(id(y), id(x)) != id(x):
                return False
            continue
        if type(x) is not type(y):
            return False
        if type(x) is Struct:
            if x.name != y.name or len(x.args) != len(y.args):
                return False
            stack.extend(zip(x.args, y.args))
        elif type(x) is float:
            if repr(x) != repr(y):
                return False
        elif x != y and x is not y:
            return False
    return True
