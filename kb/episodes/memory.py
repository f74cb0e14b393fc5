"""How two episodes relate, for the store's memory organization (§5 of DESIGN.md).

Two episodes are compared as the term m(FOp, FDg, Skeleton, Info): the key,
the abstract skeleton with its features, and the info facts that tie the
key to further values (the part type of a defective component). Comparing
the info too keeps a merge from losing what instantiation proves.

  subsumes(G, S)   G is as general as S: one binding of G's variables makes
                   G identical to S (S's variables are taken as constants).
  relation(A, B)   "same" (each subsumes the other: equal up to renaming),
                   "general" (A strictly subsumes B), "specific" (B strictly
                   subsumes A), or None.

An episode that subsumes another covers every failure the other covers,
with a plan of the same shape, so the store keeps the more general one of
the two (store.EpisodeStore.learn). The matching is one-way and pure: no
engine, no trail, nothing bound.
"""
from __future__ import annotations

from typing import Any

from recall.lang.terms import NIL, Struct, Var, deref, term_equal


def comparable(fop: Any, fdg: Any, skeleton: Any, details: Any) -> Any:
    """The term two episodes are compared by."""
    d = deref(details)
    info = d.args[0] if type(d) is Struct and d.name == "details" and d.args else NIL
    return Struct("m", (fop, fdg, skeleton, info))


def subsumes(general: Any, specific: Any) -> bool:
    """True when a binding of `general`'s variables alone makes it `specific`
    (the two share no variables: they come from separate reads)."""
    binding: dict[int, Any] = {}
    stack = [(general, specific)]
    while stack:
        g, s = stack.pop()
        g, s = deref(g), deref(s)
        if type(g) is Var:
            bound = binding.get(id(g))
            if bound is None:
                binding[id(g)] = s
            elif not term_equal(bound, s):
                return False
            continue
        if type(g) is not type(s):
            return False
        if type(g) is Struct:
            if g.name != s.name or len(g.args) != len(s.args):
                return False
            stack.extend(zip(g.args, s.args))
        elif g != s:
            return False
    return True


def relation(a: Any, b: Any) -> str | None:
    """How `a` stands to `b`: "same", "general", "specific" or None."""
    ab, ba = subsumes(a, b), subsumes(b, a)
    if ab and ba:
        return "same"
    if ab:
        return "general"
    if ba:
        return "specific"
    return None

