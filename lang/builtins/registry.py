"""One table of builtins per family module.

A family module creates `BUILTINS = Registry("atoms")` and registers each
predicate with a named function (`@BUILTINS.det("atom_length", 2)` above
`def bi_atom_length(e, a)`), so a traceback or a grep names the predicate.
Registering a key twice, in one family or across families, fails at import.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable

from ..dispatch import K_DET, K_NONDET

Key = tuple[str, int]


class DuplicateBuiltin(Exception):
    """A predicate registered twice: a programming error, raised at import."""


class Registry:
    """The builtins of one family: (name, arity) -> (engine kind, function)."""

    def __init__(self, family: str) -> None:
        self.family = family
        self.entries: dict[Key, tuple[int, Callable]] = {}

    def add(self, key: Key, kind: int, fn: Callable) -> None:
        if key in self.entries:
            raise DuplicateBuiltin(f"{key[0]}/{key[1]} registered twice in the {self.family} builtins")
        self.entries[key] = (kind, fn)

    def det(self, name: str, arity: int) -> Callable[[Callable], Callable]:
        """Register a deterministic builtin: fn(engine, args) -> bool."""
        def register(fn: Callable) -> Callable:
            self.add((name, arity), K_DET, fn)
            return fn
        return register

    def nondet(self, name: str, arity: int) -> Callable[[Callable], Callable]:
        """Register a nondeterministic builtin: a generator fn(engine, args)."""
        def register(fn: Callable) -> Callable:
            self.add((name, arity), K_NONDET, fn)
            return fn
        return register

    def alias(self, name: str, arity: int, target: Key) -> None:
        """Another name for a predicate registered above in this family."""
        self.add((name, arity), *self.entries[target])


def merge(registries: Iterable[Registry], reserved: Iterable[Key] = ()) -> dict[Key, tuple[int, Callable]]:
    """All families in one table; a key in two families, or one the engine
    reserves for its control constructs, is a DuplicateBuiltin."""
    table: dict[Key, tuple[int, Callable]] = {}
    owner: dict[Key, str] = {key: "control" for key in reserved}
    for reg in registries:
        for key, entry in reg.entries.items():
            if key in owner:
                raise DuplicateBuiltin(f"{key[0]}/{key[1]} registered by both the {owner[key]} "
                                       f"and the {reg.family} builtins")
            owner[key] = reg.family
            table[key] = entry
    return table

