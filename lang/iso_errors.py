"""The ISO error terms, and the exception that carries a Prolog ball.

This is the floor everything in lang/ raises from: the machine, the builtins,
arithmetic, streams, frames and consult all build `error(Formal, Context)`
terms here (as SWI-Prolog's library(error) does for Prolog code), so none of
them has to import the machine that catches them. It depends on terms only.
"""
from __future__ import annotations

from typing import Any

from .terms import Atom, Struct, Var


class PrologThrow(Exception):
    """A Prolog exception in flight inside the machine."""

    def __init__(self, term: Any) -> None:
        self.term = term


def _error(formal: Any) -> PrologThrow:
    """error(Formal, _): the context is left for the machine to fill in."""
    return PrologThrow(Struct("error", (formal, Var())))


def type_error(kind: str, culprit: Any) -> PrologThrow:
    return _error(Struct("type_error", (Atom(kind), culprit)))


def instantiation_error() -> PrologThrow:
    return _error(Atom("instantiation_error"))


def domain_error(kind: str, culprit: Any) -> PrologThrow:
    return _error(Struct("domain_error", (Atom(kind), culprit)))


def existence_error(kind: str, culprit: Any) -> PrologThrow:
    return _error(Struct("existence_error", (Atom(kind), culprit)))


def evaluation_error(kind: str) -> PrologThrow:
    return _error(Struct("evaluation_error", (Atom(kind),)))


def memory_error_term() -> Struct:
    """resource_error(memory), as SWI-Prolog raises it when its stacks are full."""
    return Struct("error", (Struct("resource_error", (Atom("memory"),)), Var()))


def representation_error(kind: str) -> PrologThrow:
    return _error(Struct("representation_error", (Atom(kind),)))


def permission_error(action: str, kind: str, culprit: Any) -> PrologThrow:
    return _error(Struct("permission_error", (Atom(action), Atom(kind), culprit)))


def uninstantiation_error(culprit: Any) -> PrologThrow:
    return _error(Struct("uninstantiation_error", (culprit,)))


def syntax_error(message: str) -> PrologThrow:
    return _error(Struct("syntax_error", (Atom(message),)))


def indicator(name: str, arity: int) -> Struct:
    """Name/Arity, the culprit of permission and existence errors on predicates."""
    return Struct("/", (Atom(name), arity))
