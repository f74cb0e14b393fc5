"""The condition language of operators, features and diagnoses, parsed once.

A condition is a term, evaluated against a planning state plus the static kb
(holds/1 in lang/library.pl is its definition in Prolog):

    [C1, C2, ...] and (C1, C2)   conjunction
    (C1 ; C2)                    disjunction
    not(C) and \\+ C              negation as failure
    all(X, List, C)              C for every X in List
    A -> B                       implication: no proof of A without one of B
                                 (inside all/3, as Fig. 2 writes it)
    anything else                a literal: a fluent (answered from the state)
                                 or a static goal (proved by the engine)

`parse` turns a term into a tree of the node classes below, once; the
visitors here (`to_goal`, `literals`, `positive_keys`, `negated`) and the
ones in the operator compiler, the generalizer, the PDDL export and the
grounder all walk that tree, so they agree on what every construct means.
Nodes keep the term they were parsed from (`term`): its variables are the
condition's, so a proof's bindings show through them.
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from recall.lang.terms import NIL, TRUE, Struct, deref, functor_key, to_list

NOT = "\\+"


@dataclass(frozen=True, eq=False)
class Lit:
    term: Any

    @property
    def key(self) -> tuple[str, int]:
        t = deref(self.term)
        return functor_key(t)


@dataclass(frozen=True, eq=False)
class Not:
    body: Cond
    term: Any


@dataclass(frozen=True, eq=False)
class And:
    items: tuple[Cond, ...]
    term: Any


@dataclass(frozen=True, eq=False)
class Or:
    left: Cond
    right: Cond
    term: Any


@dataclass(frozen=True, eq=False)
class All:
    var: Any           # the bound variable X
    items: Any         # the List term
    body: Cond
    term: Any


@dataclass(frozen=True, eq=False)
class Implies:
    ante: Cond
    cons: Cond
    term: Any


Cond = Lit | Not | And | Or | All | Implies


def parse(t: Any) -> Cond:
    """The condition tree of a term (iterative over long conjunction lists)."""
    t = deref(t)
    if t is NIL or (type(t) is Struct and t.name == "." and len(t.args) == 2):
        items = to_list(t)
        if items is not None:
            return And(tuple(parse(x) for x in items), t)
    if type(t) is Struct:
        n, a = t.name, t.args
        if (n == "not" or n == NOT) and len(a) == 1:
            return Not(parse(a[0]), t)
        if n == "all" and len(a) == 3:
            return All(deref(a[0]), a[1], parse(a[2]), t)
        if n == "->" and len(a) == 2:
            return Implies(parse(a[0]), parse(a[1]), t)
        if n == "," and len(a) == 2:
            return And((parse(a[0]), parse(a[1])), t)
        if n == ";" and len(a) == 2:
            return Or(parse(a[0]), parse(a[1]), t)
    return Lit(t)


def conj(goals: list[Any]) -> Any:
    """A ','-conjunction of goals (true for none)."""
    goals = [g for g in goals if g is not TRUE]
    if not goals:
        return TRUE
    out = goals[-1]
    for g in reversed(goals[:-1]):
        out = Struct(",", (g, out))
    return out


def to_goal(c: Cond | Any) -> Any:
    """The condition as a Prolog goal (what holds/1 would run)."""
    if not isinstance(c, (Lit, Not, And, Or, All, Implies)):
        c = parse(c)
    if type(c) is Lit:
        return c.term
    if type(c) is And:
        return conj([to_goal(x) for x in c.items])
    if type(c) is Not:
        return Struct(NOT, (to_goal(c.body),))
    if type(c) is All:
        return Struct(NOT, (Struct(",", (Struct("member", (c.var, c.items)),
                                         Struct(NOT, (to_goal(c.body),)))),))
    if type(c) is Implies:
        return Struct(NOT, (Struct(",", (to_goal(c.ante), Struct(NOT, (to_goal(c.cons),)))),))
    return Struct(";", (to_goal(c.left), to_goal(c.right)))


def literals(c: Cond, positive: bool = True) -> Iterator[tuple[Lit, bool]]:
    """Every literal with its polarity: True where the condition needs it to
    hold, False where it needs it not to (under a negation, or in the
    antecedent of an implication)."""
    stack: list[tuple[Cond, bool]] = [(c, positive)]
    while stack:
        node, pol = stack.pop()
        t = type(node)
        if t is Lit:
            yield node, pol
        elif t is And:
            stack.extend((x, pol) for x in reversed(node.items))
        elif t is Not:
            stack.append((node.body, not pol))
        elif t is All:
            stack.append((node.body, pol))
        elif t is Implies:
            stack.append((node.cons, pol))
            stack.append((node.ante, not pol))
        else:
            stack.append((node.right, pol))
            stack.append((node.left, pol))


def positive_keys(conds: list[Cond]) -> set[tuple[str, int]]:
    """The predicates a set of conditions needs to hold somewhere."""
    return {lit.key for c in conds for lit, pol in literals(c) if pol}


def negated(c: Cond) -> list[Any]:
    """The literal terms directly under a negation, anywhere in the condition."""
    out = []
    stack = [c]
    while stack:
        node = stack.pop()
        t = type(node)
        if t is Not:
            if type(node.body) is Lit:
                out.append(node.body.term)
            else:
                stack.append(node.body)
        elif t is And:
            stack.extend(reversed(node.items))
        elif t is All:
            stack.append(node.body)
        elif t is Implies:
            stack.extend((node.cons, node.ante))
        elif t is Or:
            stack.extend((node.right, node.left))
    return out


def is_literal(t: Any) -> bool:
    """A plain literal: no connective at its top."""
    return type(parse(t)) is Lit
