"""Predicates and their clauses, with first-argument indexing.

Each predicate keeps its clauses in order plus, per first-argument key, the
ordered list of clauses that can match that key (those with that key and those
with a variable first argument). A call with a bound first argument therefore
looks at only the clauses that may match, and a call whose last candidate is
tried leaves no choicepoint behind -- what makes deep recursion run in
constant choicepoint space.

assertz appends in place (a running call iterates a length fixed at call
time, so it does not see the new clause: the logical update view); asserta
and retract replace the lists instead of mutating them.
"""
from __future__ import annotations

from typing import Any

from .compile import Clause, CStruct, clause_first_key, head_args, index_key
from .terms import Struct, deref

CHANGES = [0]      # clauses added or removed, ever: what invalidates tables (lang.tabling)
UNBUILT = object()  # a Pred's loop before its first call (lang.codegen_loop)


class Pred:
    __slots__ = ("name", "arity", "clauses", "index", "var_clauses", "dynamic",
                 "defined", "source", "discontiguous", "multifile", "arg_indexes", "loop")

    def __init__(self, name: str, arity: int) -> None:
        self.name = name
        self.arity = arity
        self.clauses: list[Clause] = []
        self.index: dict[Any, list[Clause]] = {}
        self.var_clauses: list[Clause] = []
        self.dynamic = False
        self.defined = False
        self.source: str | None = None
        self.discontiguous = False
        self.multifile = False      # other files may add clauses (not a redefinition)
        # argument position -> (key -> candidate clauses, the clauses with a
        # variable there), or the number of clauses there were when that
        # argument did not narrow them (looked at again once they double):
        # built by the first call that needs it, kept up to date by assertz,
        # dropped by asserta and retract
        self.arg_indexes: dict[int, tuple[dict[Any, list[Clause]], list[Clause]] | int] = {}
        # its clauses as a loop (lang.codegen_loop), None when they are not
        # of that shape; made by the first call, dropped by every change
        self.loop: Any = UNBUILT

    @property
    def indicator(self) -> str:
        return f"{self.name}/{self.arity}"

    def candidates(self, first_arg: Any) -> list[Clause]:
        """Clauses that may match a call whose first argument is `first_arg`
        (already dereferenced); all clauses when it is unbound."""
        if self.arity == 0:
            return self.clauses
        key = index_key(first_arg)
        if key is None:
            return self.clauses
        bucket = self.index.get(key)
        if bucket is None:
            return self.var_clauses
        return bucket

    def by_argument(self, args: tuple, clauses: list[Clause]) -> list[Clause]:
        """Narrow `clauses` (every candidate the first argument allows, many)
        by the first other argument of the call that is bound and indexes
        well, as SWI-Prolog's just-in-time indexes do: mate(_, peg2, ...)
        looks at the clauses that can have peg2 there, in their order."""
        for j in range(1, self.arity):
            key = index_key(deref(args[j]))
            if key is None:
                continue
            ix = self.arg_indexes.get(j)
            if ix is None or (type(ix) is int and len(self.clauses) >= 2 * ix):
                ix = self.arg_indexes[j] = self._arg_index(j)
            if type(ix) is int:
                continue
            found = ix[0].get(key, ix[1])
            return found if len(found) < len(clauses) else clauses
        return clauses

    def _arg_index(self, j: int) -> tuple[dict[Any, list[Clause]], list[Clause]] | int:
        index: tuple[dict[Any, list[Clause]], list[Clause]] = ({}, [])
        for clause in self.clauses:
            args = head_args(clause)
            _file(index, clause, index_key(args[j]) if j < len(args) else None)
        if len(index[0]) < 2 or len(index[1]) * 2 > len(self.clauses):
            return max(1, len(self.clauses))
        return index

    def add(self, clause: Clause, at_end: bool = True) -> None:
        self.defined = True
        CHANGES[0] += 1
        self.loop = UNBUILT
        if self.arg_indexes:
            if at_end:
                args = head_args(clause)
                for j, ix in self.arg_indexes.items():
                    if type(ix) is not int:
                        _file(ix, clause, index_key(args[j]) if j < len(args) else None)
            else:
                self.arg_indexes = {}
        key = clause_first_key(clause) if self.arity else None
        if at_end:
            self.clauses.append(clause)
            _file((self.index, self.var_clauses), clause, key)
            return
        self.clauses = [clause] + self.clauses
        if key is None:
            self.var_clauses = [clause] + self.var_clauses
            self.index = {k: [clause] + b for k, b in self.index.items()}
        else:
            bucket = self.index.get(key)
            self.index[key] = [clause] + (bucket if bucket is not None else self.var_clauses)

    def extend(self, clauses: list[Clause]) -> None:
        """add(clause) for each of `clauses`, in order, in one pass."""
        if not clauses:
            return
        self.defined = True
        CHANGES[0] += 1
        self.loop = UNBUILT
        for j, ix in self.arg_indexes.items():
            if type(ix) is not int:
                for clause in clauses:
                    args = head_args(clause)
                    _file(ix, clause, index_key(args[j]) if j < len(args) else None)
        self.clauses.extend(clauses)
        index = (self.index, self.var_clauses)
        if not self.arity:
            self.var_clauses.extend(clauses)
            return
        keyed = self.index
        get = keyed.get
        unkeyed = self.var_clauses
        for clause in clauses:
            head = clause.head
            key = index_key(head.args[0]) if type(head) in (Struct, CStruct) else None
            if key is None:
                _file(index, clause, key)
                continue
            bucket = get(key)
            if bucket is not None:
                bucket.append(clause)
            else:                   # a new key (most, in a fact file): as _file files it, without the call
                keyed[key] = [*unkeyed, clause]

    def remove(self, clause: Clause) -> None:
        clause.erased = True
        CHANGES[0] += 1
        self.loop = UNBUILT
        if self.arg_indexes:
            self.arg_indexes = {}
        self.clauses = [c for c in self.clauses if c is not clause]
        key = clause_first_key(clause) if self.arity else None
        if key is None:
            self.var_clauses = [c for c in self.var_clauses if c is not clause]
            self.index = {k: [c for c in b if c is not clause] for k, b in self.index.items()}
        else:
            bucket = self.index.get(key)
            if bucket is not None:
                self.index[key] = [c for c in bucket if c is not clause]

    def clear(self) -> None:
        CHANGES[0] += 1
        self.loop = UNBUILT
        for c in self.clauses:
            c.erased = True
        self.clauses = []
        self.index = {}
        self.var_clauses = []
        self.arg_indexes = {}


def _file(index: tuple[dict[Any, list[Clause]], list[Clause]], clause: Clause, key: Any) -> None:
    """Add a clause at the end of an index (the first argument's or another's)
    under its key there: to that key's bucket (made from the clauses with a
    variable there so far, which all precede it), or, for a variable (key
    None), to every bucket and the variable clauses."""
    keyed, unkeyed = index
    if key is None:
        unkeyed.append(clause)
        for bucket in keyed.values():
            bucket.append(clause)
    else:
        bucket = keyed.get(key)
        if bucket is None:
            bucket = keyed[key] = list(unkeyed)
        bucket.append(clause)
