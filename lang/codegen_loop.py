"""Deterministic self-recursion compiled to a loop: what a WAM does with
switch_on_term and last-call optimization, for predicates shaped like
append/3.

A predicate qualifies when it is static, has 2..MAX_CLAUSES clauses, each
clause's first head argument is an atom or a compound term of a functor no
other clause has, and each body is empty or one call to the predicate
itself, at least one of them such a call. A call whose first argument is
bound then matches at most one clause, so it leaves no choicepoint, and
the recursive call is the last thing the clause does: the generated
function unifies the head, builds the arguments of the next call and goes
round again, where the machine would make a Goal and a continuation for
each inference and dispatch it (naive reverse: nine in ten inferences).

    loop(args, trail, unify, nxt, height, budget) -> (continuation, extra)

`extra` is the inferences done past the first (which the machine counted
before the call); the function stops after `budget` of them and hands the
next call back as a continuation, so the machine's inference limit and
memory polls fall where they would without it. The continuation is None
when the first call is not one it takes (its first argument unbound, or
of no clause's functor): the machine runs that call as before. False: a
head did not match (the machine undoes the trail and backtracks).

The function is made on the predicate's first call and dropped when its
clauses change (lang.database.Pred: add, extend, remove, clear) or its
table entry is bound to something else (Machine.set_entry: `:- table`).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from .codegen import _Gen, define, eligible
from .compile import CStruct, head_args
from .dispatch import K_USER
from .terms import Atom, Struct

MAX_CLAUSES = 4


def _first_key(clause: Any) -> tuple[str, int] | Atom | None:
    """What the clause's first head argument selects on: an atom, or
    (functor, arity) -- not compile.index_key's, which keys a compound by
    its name alone (the loop's test must be exact)."""
    args = head_args(clause)
    if not args:
        return None
    a = args[0]
    if type(a) is Atom:
        return a
    if type(a) in (CStruct, Struct):
        return (a.name, len(a.args))
    return None


def _self_call(clause: Any, name: str, arity: int) -> bool | None:
    """True: one body goal, a call to name/arity; False: no body; None: anything else."""
    if not clause.body:
        return False
    if len(clause.body) != 1:
        return None
    g = clause.body[0]
    return True if type(g) in (CStruct, Struct) and g.name == name and len(g.args) == arity else None


def qualifies(pred: Any, engine: Any) -> bool:
    """Whether `pred` has the shape, and its calls dispatch to it (not a
    tabled or fluent predicate's, whose calls go elsewhere)."""
    clauses = pred.clauses
    if pred.dynamic or not pred.arity or not 2 <= len(clauses) <= MAX_CLAUSES:
        return False
    entry = engine.table.get((pred.name, pred.arity))
    if type(entry) is not list or entry[0] != K_USER or entry[1] is not pred:
        return False
    keys = set()
    calls = 0
    for c in clauses:
        if c.erased or c.fn is None or not eligible(c):
            return False
        key = _first_key(c)
        if key is None or key in keys:
            return False
        keys.add(key)
        call = _self_call(c, pred.name, pred.arity)
        if call is None:
            return False
        calls += call
    return calls > 0


def _first_arg(g: _Gen, p: Any) -> None:
    """The head's first argument, `a0` known to have its atom or functor."""
    if type(p) is Atom:
        return
    if type(p) is not CStruct:                     # a ground compound: all of it to match
        g.unify_code(3, p, "a0")
        return
    xa = g.fresh()
    g.emit(3, f"{xa} = a0.args")
    for k, arg in enumerate(p.args):
        g.unify_value(3, arg, f"{xa}[{k}]")


def loop_function(pred: Any, engine: Any) -> Callable | None:
    """The loop of `pred`, or None when it does not qualify."""
    if not qualifies(pred, engine):
        return None
    g = _Gen(engine)
    g.failure = "return False, extra"
    g.push = "push"
    entry = g.const(engine.entry_for((pred.name, pred.arity)))
    xs = ", ".join(f"x{k}" for k in range(pred.arity))
    g.emit(0, "def loop(args, trail, unify, nxt, height, budget):")
    g.emit(1, "extra = -1")
    g.emit(1, f"{xs}, = args")           # the call's arguments in locals, from one call to the next
    g.emit(1, "push = trail.append")
    g.emit(1, "while True:")
    g.emit(2, "a0 = x0")
    g.deref(2, "a0")
    # the recursive clauses first: their keys are the ones a long run meets
    # (the keys are disjoint: the order of the tests changes nothing else)
    for n, clause in enumerate(sorted(pred.clauses, key=lambda c: not c.body)):
        key = _first_key(clause)
        test = (f"a0 is {g.const(key)}" if type(key) is Atom else
                f"type(a0) is Struct and a0.name == {key[0]!r} and len(a0.args) == {key[1]}")
        g.emit(2, f"{'if' if n == 0 else 'elif'} {test}:")
        g.emit(3, "extra += 1")
        g.seen = set()
        for k, p in enumerate(clause.head.args):
            if k == 0:
                _first_arg(g, p)
            else:
                g.unify_value(3, p, f"x{k}", f"a{k}")
        if not clause.body:
            g.emit(3, "return nxt, extra")
            continue
        call = clause.body[0]
        g.declare_fresh(3, call)
        built = ", ".join(g.build(3, a) for a in call.args)
        g.emit(3, f"{xs}, = {built},")
        g.emit(3, "if extra >= budget: break")
        g.emit(3, "continue")
    g.emit(2, "elif extra < 0: return None, 0")      # not a call it takes: the machine's
    g.emit(2, "else: break")                         # the same for a later call, handed back
    g.emit(1, f"t = new(Goal); t.name = {pred.name!r}; t.args = ({xs},); t.entry = {entry}")
    g.emit(1, "return (t, height, nxt), extra")
    key = getattr(pred.clauses[0].fn, "text_key", None)     # the text its clauses' code is kept with
    return define(g, "loop", f"<loop {pred.name}/{pred.arity}>", key)
