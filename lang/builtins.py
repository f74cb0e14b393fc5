"""Builtin predicates written in Python.

Deterministic builtins take `(engine, args)` and return True or False.
Nondeterministic ones are generators: each `yield True` is a solution whose
bindings the engine undoes before resuming the generator.
"""
from __future__ import annotations

import functools
import math
import time
from collections.abc import Iterator
from typing import Any

from . import arith
from .compile import _Frame, decompile
from .engine import (
    LAST,
    Engine,
    PrologThrow,
    copy_term,
    domain_error,
    existence_error,
    indicator,
    instantiation_error,
    permission_error,
    type_error,
)
from .errors import Halt
from .memory import memory_limit, reserve_cells, set_memory_limit
from .terms import (
    NIL,
    TRUE,
    Atom,
    PString,
    Struct,
    Var,
    compare_terms,
    deref,
    is_acyclic,
    is_ground,
    list_items,
    mklist,
    resolve,
    term_equal,
    to_list,
    variables_of,
)
from .textutil import chars, codes, number_from_text, parse_number, text_of
from .writer import Writer, write_canonical

sort_key = functools.cmp_to_key(compare_terms)


def proper_list(t: Any) -> list[Any]:
    items, tail = list_items(t)
    if tail is NIL:
        return items
    if type(tail) is Var:
        raise instantiation_error()
    raise type_error("list", t)


def typed_arg(t: Any, kind: str, types: tuple) -> Any:
    """A builtin's argument, dereferenced and checked: instantiation_error
    when unbound, type_error(kind, t) when not of one of `types`."""
    t = deref(t)
    if type(t) is Var:
        raise instantiation_error()
    if type(t) not in types:
        raise type_error(kind, t)
    return t


def int_arg(t: Any) -> int:
    return typed_arg(t, "integer", (int,))


def atom_arg(t: Any) -> Atom:
    return typed_arg(t, "atom", (Atom,))


def callable_arg(t: Any) -> Any:
    return typed_arg(t, "callable", (Atom, Struct))


def pred_key(t: Any) -> tuple[str, int]:
    """Name/Arity to a table key."""
    t = deref(t)
    if type(t) is Var:
        raise instantiation_error()
    if type(t) is Struct and t.name == "/" and len(t.args) == 2:
        name, arity = deref(t.args[0]), deref(t.args[1])
        if type(name) is Var or type(arity) is Var:
            raise instantiation_error()
        if type(name) is not Atom:
            raise type_error("atom", name)
        if type(arity) is not int:
            raise type_error("integer", arity)
        return (name.name, arity)
    raise type_error("predicate_indicator", t)


def install(e: Engine) -> None:
    det, nondet = e.det, e.nondet

    # -- unification and comparison ------------------------------------------
    det("=", 2)(lambda e, a: e.unify(a[0], a[1]))

    @det("\\=", 2)
    def _(e: Engine, a: tuple) -> bool:
        mark = len(e.trail)
        ok = e.unify(a[0], a[1])
        e.undo_to(mark)
        return not ok

    @det("unify_with_occurs_check", 2)
    def _(e: Engine, a: tuple) -> bool:
        mark = len(e.trail)
        if not e.unify(a[0], a[1]):
            return False
        if not is_acyclic(a[0]):        # the unifier made a cycle: X = f(X)
            e.undo_to(mark)
            return False
        return True

    det("==", 2)(lambda e, a: term_equal(a[0], a[1]))
    det("\\==", 2)(lambda e, a: not term_equal(a[0], a[1]))
    det("@<", 2)(lambda e, a: compare_terms(a[0], a[1]) < 0)
    det("@>", 2)(lambda e, a: compare_terms(a[0], a[1]) > 0)
    det("@=<", 2)(lambda e, a: compare_terms(a[0], a[1]) <= 0)
    det("@>=", 2)(lambda e, a: compare_terms(a[0], a[1]) >= 0)

    @det("compare", 3)
    def _(e: Engine, a: tuple) -> bool:
        c = compare_terms(a[1], a[2])
        order = deref(a[0])
        if type(order) not in (Var, Atom):
            raise type_error("atom", order)
        if type(order) is Atom and order.name not in ("<", ">", "="):
            raise domain_error("order", order)
        return e.unify(a[0], Atom("<" if c < 0 else ">" if c > 0 else "="))

    # -- type checks ------------------------------------------------------------
    det("var", 1)(lambda e, a: type(deref(a[0])) is Var)
    det("nonvar", 1)(lambda e, a: type(deref(a[0])) is not Var)
    det("atom", 1)(lambda e, a: type(deref(a[0])) is Atom)
    det("number", 1)(lambda e, a: type(deref(a[0])) in (int, float))
    det("integer", 1)(lambda e, a: type(deref(a[0])) is int)
    det("float", 1)(lambda e, a: type(deref(a[0])) is float)
    det("atomic", 1)(lambda e, a: type(deref(a[0])) in (Atom, int, float, PString))
    det("compound", 1)(lambda e, a: type(deref(a[0])) is Struct)
    det("callable", 1)(lambda e, a: type(deref(a[0])) in (Atom, Struct))
    det("is_list", 1)(lambda e, a: to_list(a[0]) is not None)
    det("string", 1)(lambda e, a: type(deref(a[0])) is PString)
    det("ground", 1)(lambda e, a: is_ground(a[0]))
    det("is_dict", 1)(lambda e, a: False)
    det("blob", 2)(lambda e, a: type(deref(a[0])) is Atom and e.unify(a[1], Atom("text")))

    # -- arithmetic -----------------------------------------------------------
    det("is", 2)(lambda e, a: e.unify(a[0], arith.evaluate(a[1])))
    det("=:=", 2)(lambda e, a: arith.compare_numbers(a[0], a[1]) == 0)
    det("=\\=", 2)(lambda e, a: arith.compare_numbers(a[0], a[1]) != 0)
    det("<", 2)(lambda e, a: arith.compare_numbers(a[0], a[1]) < 0)
    det(">", 2)(lambda e, a: arith.compare_numbers(a[0], a[1]) > 0)
    det("=<", 2)(lambda e, a: arith.compare_numbers(a[0], a[1]) <= 0)
    det(">=", 2)(lambda e, a: arith.compare_numbers(a[0], a[1]) >= 0)

    @det("succ", 2)
    def _(e: Engine, a: tuple) -> bool:
        x, y = deref(a[0]), deref(a[1])
        if type(x) is int:
            if x < 0:
                raise type_error("not_less_than_zero", x)
            return e.unify(y, x + 1)
        if type(y) is int:
            if y <= 0:
                if y < 0:
                    raise type_error("not_less_than_zero", y)
                return False
            return e.unify(x, y - 1)
        if type(x) is Var and type(y) is Var:
            raise instantiation_error()
        raise type_error("integer", x if type(x) is not Var else y)

    @det("plus", 3)
    def _(e: Engine, a: tuple) -> bool:
        x, y, z = (deref(t) for t in a)
        if type(x) is int and type(y) is int:
            return e.unify(z, x + y)
        if type(x) is int and type(z) is int:
            return e.unify(y, z - x)
        if type(y) is int and type(z) is int:
            return e.unify(x, z - y)
        raise instantiation_error()

    # -- term construction and inspection ----------------------------------------
    @det("functor", 3)
    def _(e: Engine, a: tuple) -> bool:
        t = deref(a[0])
        if type(t) is Var:
            name, n = deref(a[1]), deref(a[2])
            if type(name) is Var or type(n) is Var:
                raise instantiation_error()
            if type(n) is not int:
                raise type_error("integer", n)
            if n == 0:
                return e.unify(t, name)
            if type(name) is Struct:
                raise type_error("atomic", name)
            if type(name) is not Atom:
                raise type_error("atom", name)
            return e.unify(t, Struct(name.name, tuple(Var() for _ in range(n))))
        if type(t) is Struct:
            return e.unify(a[1], Atom(t.name)) and e.unify(a[2], len(t.args))
        return e.unify(a[1], t) and e.unify(a[2], 0)

    @nondet("arg", 3)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        n, t = deref(a[0]), deref(a[1])
        if type(t) is Var:
            raise instantiation_error()
        if type(t) is not Struct:
            raise type_error("compound", t)
        if type(n) is int:
            if 1 <= n <= len(t.args) and e.unify(a[2], t.args[n - 1]):
                yield LAST
            return
        if type(n) is not Var:
            raise type_error("integer", n)
        for i, arg in enumerate(t.args, 1):
            mark = len(e.trail)
            if e.unify(n, i) and e.unify(a[2], arg):
                yield True
            e.undo_to(mark)

    @det("=..", 2)
    def _(e: Engine, a: tuple) -> bool:
        t = deref(a[0])
        if type(t) is Struct:
            return e.unify(a[1], mklist([Atom(t.name), *t.args]))
        if type(t) is not Var:
            return e.unify(a[1], mklist([t]))
        items, tail = list_items(a[1])
        if type(tail) is Var:
            raise instantiation_error()
        if tail is not NIL or not items:
            raise domain_error("non_empty_list", NIL)
        head = deref(items[0])
        if len(items) == 1:
            return e.unify(t, head)
        if type(head) is Var:
            raise instantiation_error()
        if type(head) is not Atom:
            raise type_error("atom", head)
        return e.unify(t, Struct(head.name, tuple(items[1:])))

    det("copy_term", 2)(lambda e, a: e.unify(a[1], copy_term(a[0])))
    det("term_variables", 2)(lambda e, a: e.unify(a[1], mklist(variables_of(a[0]))))

    @det("setarg", 3)
    def _(e: Engine, a: tuple) -> bool:
        n, t = int_arg(a[0]), deref(a[1])
        if type(t) is not Struct or not 1 <= n <= len(t.args):
            return False
        old = t.args
        t.args = old[:n - 1] + (deref(a[2]),) + old[n:]
        e.trail.append(lambda: setattr(t, "args", old))
        return True

    @det("nb_setarg", 3)
    def _(e: Engine, a: tuple) -> bool:
        n, t = int_arg(a[0]), deref(a[1])
        if type(t) is not Struct or not 1 <= n <= len(t.args):
            return False
        t.args = t.args[:n - 1] + (resolve(a[2]),) + t.args[n:]
        return True

    # -- atoms and strings ------------------------------------------------------
    @det("atom_length", 2)
    def _(e: Engine, a: tuple) -> bool:
        t = deref(a[0])
        if type(t) is Var:
            raise instantiation_error()
        if type(t) is Struct:
            raise type_error("atom", t)
        n = deref(a[1])
        if type(n) not in (Var, int):
            raise type_error("integer", n)
        return e.unify(n, len(text_of(t)))

    det("string_length", 2)(lambda e, a: e.unify(a[1], len(text_of(a[0]))))

    def _text_pair(to_list_fn: Any, from_kind: str) -> Any:
        def impl(e: Engine, a: tuple) -> bool:
            t = deref(a[0])
            if type(t) is not Var:
                return e.unify(a[1], to_list_fn(text_of(t)))
            return e.unify(t, Atom(text_of(a[1], from_kind)))
        return impl

    det("atom_codes", 2)(_text_pair(codes, "list"))
    det("atom_chars", 2)(_text_pair(chars, "list"))

    @det("char_code", 2)
    def _(e: Engine, a: tuple) -> bool:
        c = deref(a[0])
        if type(c) is Atom:
            return e.unify(a[1], ord(c.name))
        code = deref(a[1])
        if type(code) is Var:
            raise instantiation_error()
        return e.unify(c, Atom(chr(int_arg(code))))

    def _number_pair(to_list_fn: Any) -> Any:
        def impl(e: Engine, a: tuple) -> bool:
            t = deref(a[1])
            if type(t) is PString or (type(t) is not Var and to_list(t) is not None and is_ground(t)):
                return e.unify(a[0], number_from_text(text_of(t, "list"), t))
            n = deref(a[0])
            if type(n) is Var:
                raise instantiation_error()
            if type(n) not in (int, float):
                raise type_error("number", n)
            return e.unify(t, to_list_fn(text_of(n)))
        return impl

    det("number_codes", 2)(_number_pair(codes))
    det("number_chars", 2)(_number_pair(chars))

    @det("atom_number", 2)
    def _(e: Engine, a: tuple) -> bool:
        t = deref(a[0])
        if type(t) is Var:
            n = deref(a[1])
            if type(n) is Var:
                raise instantiation_error()
            return e.unify(t, Atom(text_of(n)))
        if type(t) is not Atom:
            raise type_error("atom", t)
        value = parse_number(t.name)
        return value is not None and e.unify(a[1], value)

    @det("number_string", 2)
    def _(e: Engine, a: tuple) -> bool:
        s = deref(a[1])
        if type(s) is not Var:
            value = parse_number(text_of(s))
            return value is not None and e.unify(a[0], value)
        return e.unify(s, PString(text_of(a[0])))

    @det("atom_string", 2)
    def _(e: Engine, a: tuple) -> bool:
        t = deref(a[0])
        if type(t) is not Var:
            return e.unify(a[1], PString(text_of(t)))
        return e.unify(t, Atom(text_of(a[1])))

    det("string_chars", 2)(lambda e, a: e.unify(a[1], chars(text_of(a[0]))) if type(deref(a[0])) is not Var
                           else e.unify(a[0], PString(text_of(a[1], "list"))))
    det("string_codes", 2)(lambda e, a: e.unify(a[1], codes(text_of(a[0]))) if type(deref(a[0])) is not Var
                           else e.unify(a[0], PString(text_of(a[1], "list"))))
    det("string_code", 3)(lambda e, a: 1 <= int_arg(a[0]) <= len(text_of(a[1])) and
                          e.unify(a[2], ord(text_of(a[1])[int_arg(a[0]) - 1])))
    det("string_to_atom", 2)(lambda e, a: e.unify(a[1], Atom(text_of(a[0]))) if type(deref(a[0])) is not Var
                             else e.unify(a[0], PString(text_of(a[1]))))
    det("string", 1)(lambda e, a: type(deref(a[0])) is PString)
    det("string_concat", 3)(lambda e, a: e.unify(a[2], PString(text_of(a[0]) + text_of(a[1]))))
    det("string_lower", 2)(lambda e, a: e.unify(a[1], PString(text_of(a[0]).lower())))
    det("string_upper", 2)(lambda e, a: e.unify(a[1], PString(text_of(a[0]).upper())))
    det("upcase_atom", 2)(lambda e, a: e.unify(a[1], Atom(text_of(a[0]).upper())))
    det("downcase_atom", 2)(lambda e, a: e.unify(a[1], Atom(text_of(a[0]).lower())))
    det("term_to_atom", 2)(lambda e, a: _term_to_text(e, a, Atom))
    det("term_string", 2)(lambda e, a: _term_to_text(e, a, PString))
    det("atom_to_term", 3)(lambda e, a: _atom_to_term(e, a))

    @det("split_string", 4)
    def _(e: Engine, a: tuple) -> bool:
        text, seps, pad = text_of(a[0]), text_of(a[1]), text_of(a[2])
        if seps:
            parts, cur = [], []
            for ch in text:
                if ch in seps:
                    parts.append("".join(cur))
                    cur = []
                else:
                    cur.append(ch)
            parts.append("".join(cur))
        else:
            parts = [text]
        return e.unify(a[3], mklist([PString(p.strip(pad) if pad else p) for p in parts]))

    @nondet("atom_concat", 3)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        x, y = deref(a[0]), deref(a[1])
        if type(x) is not Var and type(y) is not Var:
            if e.unify(a[2], Atom(text_of(x) + text_of(y))):
                yield LAST
            return
        whole = deref(a[2])
        if type(whole) is Var:
            raise instantiation_error()
        text = text_of(whole)
        for i in range(len(text) + 1):
            mark = len(e.trail)
            if e.unify(x, Atom(text[:i])) and e.unify(y, Atom(text[i:])):
                yield True
            e.undo_to(mark)

    def _sub_text(make: Any) -> Any:
        def impl(e: Engine, a: tuple) -> Iterator[bool]:
            t = deref(a[0])
            if type(t) is Var:
                raise instantiation_error()
            text = text_of(t)
            n = len(text)
            sub = deref(a[4])
            if type(sub) is not Var:
                s = text_of(sub)
                start = text.find(s)
                while start != -1:
                    mark = len(e.trail)
                    if e.unify(a[1], start) and e.unify(a[2], len(s)) and e.unify(a[3], n - start - len(s)):
                        yield True
                    e.undo_to(mark)
                    start = text.find(s, start + 1)
                return
            b, l, after = deref(a[1]), deref(a[2]), deref(a[3])
            if type(b) is int and type(l) is int:
                spans = [(b, l)]
            elif type(b) is int and type(after) is int:
                spans = [(b, n - b - after)]
            elif type(l) is int and type(after) is int:
                spans = [(n - l - after, l)]
            elif type(b) is int:
                spans = [(b, k) for k in range(0, n - b + 1)]
            elif type(l) is int:
                spans = [(i, l) for i in range(0, n - l + 1)]
            elif type(after) is int:
                spans = [(i, n - after - i) for i in range(0, n - after + 1)]
            else:
                spans = [(i, k) for i in range(n + 1) for k in range(n - i + 1)]
            for start, length in spans:
                if start < 0 or length < 0 or start + length > n:
                    continue
                mark = len(e.trail)
                if e.unify(a[1], start) and e.unify(a[2], length) and \
                        e.unify(a[3], n - start - length) and e.unify(a[4], make(text[start:start + length])):
                    yield True
                e.undo_to(mark)
        return impl

    nondet("sub_atom", 5)(_sub_text(Atom))
    nondet("sub_string", 5)(_sub_text(PString))

    @det("atomic_list_concat", 2)
    def _(e: Engine, a: tuple) -> bool:
        return e.unify(a[1], Atom("".join(text_of(x) for x in proper_list(a[0]))))

    @det("atomic_list_concat", 3)
    def _(e: Engine, a: tuple) -> bool:
        sep = text_of(a[1])
        items, tail = list_items(a[0])
        if tail is NIL and all(type(deref(x)) is not Var for x in items):
            return e.unify(a[2], Atom(sep.join(text_of(x) for x in items)))
        if not sep:
            raise domain_error("non_empty_atom", a[1])
        whole = deref(a[2])
        if type(whole) is Var:
            raise instantiation_error()
        return e.unify(a[0], mklist([Atom(p) for p in text_of(whole).split(sep)]))

    @det("char_type", 2)
    def _(e: Engine, a: tuple) -> bool:
        c = text_of(a[0])
        kind = deref(a[1])
        if type(kind) is Atom:
            checks = {"alpha": lambda ch: ch.isalnum() or ch == "_", "alnum": str.isalnum,
                      "digit": str.isdigit, "space": str.isspace, "white": lambda ch: ch in " \t",
                      "upper": str.isupper, "lower": str.islower, "punct": lambda ch: not ch.isalnum() and ch.isprintable() and not ch.isspace(),
                      "csym": lambda ch: ch.isalnum() or ch == "_", "csymf": lambda ch: ch.isalpha() or ch == "_",
                      "graph": lambda ch: ch.isprintable() and not ch.isspace(), "end_of_line": lambda ch: ch in "\n\r"}
            fn = checks.get(kind.name)
            return bool(fn and c and fn(c))
        if type(kind) is Struct and kind.name == "digit" and len(kind.args) == 1:
            return c.isdigit() and e.unify(kind.args[0], int(c))
        if type(kind) is Struct and kind.name in ("to_lower", "to_upper") and len(kind.args) == 1:
            return e.unify(kind.args[0], Atom(c.lower() if kind.name == "to_lower" else c.upper()))
        return False

    # -- lists ---------------------------------------------------------------
    @nondet("length", 2)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        items, tail = list_items(a[0])
        n = deref(a[1])
        if type(n) not in (Var, int):
            raise type_error("integer", n)
        if tail is NIL:
            if e.unify(n, len(items)):
                yield LAST
            return
        if type(tail) is not Var:
            raise type_error("list", a[0])
        if type(n) is int:
            if n < 0:
                raise domain_error("not_less_than_zero", n)
            reserve_cells(n - len(items))
            if n >= len(items) and e.unify(tail, mklist([Var() for _ in range(n - len(items))])):
                yield LAST
            return
        k = len(items)
        while True:
            mark = len(e.trail)
            if e.unify(tail, mklist([Var() for _ in range(k - len(items))])) and e.unify(n, k):
                yield True
            e.undo_to(mark)
            k += 1

    det("msort", 2)(lambda e, a: e.unify(a[1], mklist(sorted(proper_list(a[0]), key=sort_key))))

    @det("sort", 2)
    def _(e: Engine, a: tuple) -> bool:
        return e.unify(a[1], mklist(_dedup(sorted(proper_list(a[0]), key=sort_key))))

    @det("sort", 4)
    def _(e: Engine, a: tuple) -> bool:
        key = int_arg(a[0])
        order = atom_arg(a[1]).name
        items = proper_list(a[2])

        def pick(t: Any) -> Any:
            if key == 0:
                return t
            t = deref(t)
            if type(t) is not Struct or len(t.args) < key:
                raise type_error("compound", t)
            return t.args[key - 1]
        keyed = functools.cmp_to_key(lambda x, y: compare_terms(pick(x), pick(y)))
        reverse = order in ("@>", "@>=")
        out = sorted(items, key=keyed, reverse=reverse)
        if order in ("@<", "@>"):
            dedup = []
            for t in out:
                if not dedup or compare_terms(pick(dedup[-1]), pick(t)) != 0:
                    dedup.append(t)
            out = dedup
        return e.unify(a[3], mklist(out))

    @det("keysort", 2)
    def _(e: Engine, a: tuple) -> bool:
        items = proper_list(a[0])
        for t in items:
            t = deref(t)
            if type(t) is Var:
                raise instantiation_error()
            if not (type(t) is Struct and t.name == "-" and len(t.args) == 2):
                raise type_error("pair", t)
        return e.unify(a[1], mklist(sorted(items, key=lambda t: sort_key(deref(t).args[0]))))

    @det("sum_list", 2)
    def _(e: Engine, a: tuple) -> bool:
        total: Any = 0
        for x in proper_list(a[0]):
            total = arith.BINARY["+"](total, arith.evaluate(x))
        return e.unify(a[1], total)
    e.alias(("sumlist", 2), ("sum_list", 2))

    def _extreme(pick_max: bool) -> Any:
        def impl(e: Engine, a: tuple) -> bool:
            items = proper_list(a[0])
            if not items:
                return False
            best = arith.evaluate(items[0])
            for x in items[1:]:
                v = arith.evaluate(x)
                if (v > best) if pick_max else (v < best):
                    best = v
            return e.unify(a[1], best)
        return impl

    det("max_list", 2)(_extreme(True))
    det("min_list", 2)(_extreme(False))

    @det("numlist", 3)
    def _(e: Engine, a: tuple) -> bool:
        lo, hi = int_arg(a[0]), int_arg(a[1])
        if lo > hi:
            return False
        reserve_cells(hi - lo)
        return e.unify(a[2], mklist(range(lo, hi + 1)))

    @det("memberchk", 2)
    def _(e: Engine, a: tuple) -> bool:
        items, t = list_items(a[1])
        for x in items:
            mark = len(e.trail)
            if e.unify(a[0], x):
                return True
            e.undo_to(mark)
        if type(t) is Var:
            return e.unify(t, Struct(".", (a[0], Var())))
        if type(t) is Struct:          # a cyclic list
            raise type_error("list", a[1])
        return False

    @det("list_to_set", 2)
    def _(e: Engine, a: tuple) -> bool:
        out: list[Any] = []
        for x in proper_list(a[0]):
            if not any(term_equal(x, y) for y in out):
                out.append(x)
        return e.unify(a[1], mklist(out))

    @nondet("between", 3)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        lo = int_arg(a[0])
        hi_t = deref(a[1])
        if type(hi_t) is Atom and hi_t.name in ("inf", "infinite"):
            hi = math.inf
        else:
            hi = int_arg(hi_t)
        x = deref(a[2])
        if type(x) is int:
            if lo <= x <= hi:
                yield LAST
            return
        if type(x) is not Var:
            raise type_error("integer", x)
        i = lo
        while i <= hi:
            x.ref = i
            e.trail.append(x)
            yield LAST if i == hi else True
            i += 1

    # -- the database --------------------------------------------------------
    def _assert(at_end: bool) -> Any:
        def impl(e: Engine, a: tuple) -> bool:
            term = deref(a[0])
            head = deref(term.args[0]) if type(term) is Struct and term.name == ":-" and len(term.args) == 2 else term
            if type(head) is Var:
                raise instantiation_error()
            if type(head) not in (Atom, Struct):
                raise type_error("callable", head)
            key = (head.name, len(head.args)) if type(head) is Struct else (head.name, 0)
            entry = e.table.get(key)
            if entry is not None and entry[0] != 0:
                raise permission_error("modify", "static_procedure", indicator(*key))
            p = e.pred(key)
            p.dynamic = True
            e.add_clause(term, at_end)
            return True
        return impl

    det("assert", 1)(_assert(True))
    det("assertz", 1)(_assert(True))
    det("asserta", 1)(_assert(False))

    @nondet("retract", 1)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        term = deref(a[0])
        if type(term) is Struct and term.name == ":-" and len(term.args) == 2:
            head, body = deref(term.args[0]), term.args[1]
        else:
            head, body = term, TRUE
        p = _user_pred(e, head)
        if p is None:
            return
        for clause in list(p.candidates(deref(head.args[0]) if type(head) is Struct and head.args else None)):
            if clause.erased:
                continue
            mark = len(e.trail)
            frame = _Frame()
            if e.unify(head, decompile(clause.head, frame)) and e.unify(body, _body_term(clause, frame)):
                p.remove(clause)
                yield True
                return
            e.undo_to(mark)

    @det("retractall", 1)
    def _(e: Engine, a: tuple) -> bool:
        head = callable_arg(a[0])
        key = (head.name, len(head.args)) if type(head) is Struct else (head.name, 0)
        p = e.preds.get(key)
        if p is None:
            entry = e.table.get(key)
            if entry is not None and entry[0] != 0:
                raise permission_error("modify", "static_procedure", indicator(*key))
            e.pred(key).dynamic = True
            return True
        for clause in list(p.clauses):
            mark = len(e.trail)
            if e.unify(head, decompile(clause.head)):
                p.remove(clause)
            e.undo_to(mark)
        return True

    @det("abolish", 1)
    def _(e: Engine, a: tuple) -> bool:
        key = pred_key(a[0])
        p = e.preds.get(key)
        if p is not None:
            p.clear()
        return True

    @nondet("clause", 2)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        head = callable_arg(a[0])
        p = _user_pred(e, head)
        if p is None:
            return
        for clause in list(p.clauses):
            if clause.erased:
                continue
            mark = len(e.trail)
            frame = _Frame()
            if e.unify(head, decompile(clause.head, frame)) and e.unify(a[1], _body_term(clause, frame)):
                yield True
            e.undo_to(mark)

    def _declare(attr: str) -> Any:
        def impl(e: Engine, a: tuple) -> bool:
            for spec in _spec_list(a[0]):
                p = e.pred(pred_key(spec))
                setattr(p, attr, True)
                if attr == "dynamic":
                    p.defined = True
            return True
        return impl

    det("dynamic", 1)(_declare("dynamic"))
    det("discontiguous", 1)(_declare("discontiguous"))
    det("multifile", 1)(_declare("multifile"))

    @nondet("current_predicate", 1)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        spec = deref(a[0])
        if type(spec) is Struct and spec.name == ":" and len(spec.args) == 2:
            spec = deref(spec.args[1])
        if type(spec) is not Var and not (type(spec) is Struct and spec.name == "/" and len(spec.args) == 2):
            raise type_error("predicate_indicator", spec)
        for key, p in sorted(e.preds.items()):
            if not (p.clauses or p.dynamic) or key in e.library_keys:
                continue
            mark = len(e.trail)
            if e.unify(spec, indicator(*key)):
                yield True
            e.undo_to(mark)

    @det("predicate_property", 2)
    def _(e: Engine, a: tuple) -> bool:
        head = deref(a[0])
        if type(head) not in (Atom, Struct):
            return False
        key = (head.name, len(head.args)) if type(head) is Struct else (head.name, 0)
        entry = e.table.get(key)
        if entry is None:
            return False
        prop = deref(a[1])
        if entry[0] != 0:
            return e.unify(prop, Atom("built_in")) or e.unify(prop, Atom("defined"))
        p = entry[1]
        props = ["defined"] + (["dynamic"] if p.dynamic else ["static"])
        props_terms = [Atom(x) for x in props] + [Struct("number_of_clauses", (len(p.clauses),))]
        for pt in props_terms:
            mark = len(e.trail)
            if e.unify(prop, pt):
                return True
            e.undo_to(mark)
        return False

    # -- output ---------------------------------------------------------------
    def _writer(quoted: bool, newline: bool = False) -> Any:
        def impl(e: Engine, a: tuple) -> bool:
            e.out.write(Writer(quoted, e.ops).text(a[-1]) + ("\n" if newline else ""))
            return True
        return impl

    det("write", 1)(_writer(False))
    det("print", 1)(_writer(True))
    det("writeq", 1)(_writer(True))
    det("writeln", 1)(_writer(False, True))
    det("write", 2)(_writer(False))
    det("writeq", 2)(_writer(True))
    det("writeln", 2)(_writer(False, True))
    det("write_canonical", 1)(lambda e, a: e.out.write(write_canonical(a[0])) or True)
    det("nl", 0)(lambda e, a: e.out.write("\n") or True)
    det("nl", 1)(lambda e, a: e.out.write("\n") or True)
    det("tab", 1)(lambda e, a: e.out.write(" " * arith.evaluate(a[0])) or True)
    det("put_char", 1)(lambda e, a: e.out.write(atom_arg(a[0]).name) or True)
    det("flush_output", 0)(lambda e, a: e.out.flush() or True)
    det("flush_output", 1)(lambda e, a: e.out.flush() or True)

    @det("write_term", 2)
    def _(e: Engine, a: tuple) -> bool:
        opts = {deref(o).name: deref(deref(o).args[0]) for o in proper_list(a[1])
                if type(deref(o)) is Struct and len(deref(o).args) == 1}
        quoted = opts.get("quoted") is TRUE
        ignore_ops = opts.get("ignore_ops") is TRUE
        depth = opts.get("max_depth", 0)
        e.out.write(Writer(quoted, e.ops, ignore_ops=ignore_ops,
                           max_depth=depth if type(depth) is int else 0).text(a[0]))
        return True

    from .format import format_text

    det("format", 1)(lambda e, a: e.out.write(format_text(e, text_of(a[0]), NIL)) or True)
    det("format", 2)(lambda e, a: e.out.write(format_text(e, text_of(a[0]), a[1])) or True)

    @det("format", 3)
    def _(e: Engine, a: tuple) -> bool:
        sink = deref(a[0])
        text = format_text(e, text_of(a[1]), a[2])
        if type(sink) is Struct and len(sink.args) == 1:
            kind = sink.name
            value = {"atom": Atom, "string": PString, "codes": codes, "chars": chars}.get(kind)
            if value is None:
                raise domain_error("output_sink", sink)
            return e.unify(sink.args[0], value(text))
        e.out.write(text)
        return True

    det("sformat", 3)(lambda e, a: e.unify(a[0], PString(format_text(e, text_of(a[1]), a[2]))))

    @det("with_output_to", 2)
    def _(e: Engine, a: tuple) -> bool:
        import io
        sink = deref(a[0])
        buf = io.StringIO()
        old = e.out
        e.out = buf
        try:
            ok = e.once(a[1])
        finally:
            e.out = old
        if not ok:
            return False
        text = buf.getvalue()
        kind = sink.name if type(sink) is Struct else ""
        value = {"atom": Atom, "string": PString, "codes": codes, "chars": chars}.get(kind)
        if value is None:
            raise domain_error("output_sink", sink)
        return e.unify(sink.args[0], value(text))

    # -- exceptions, flags, globals, misc ----------------------------------------
    @det("halt", 0)
    def _(e: Engine, a: tuple) -> bool:
        raise Halt(0)

    @det("halt", 1)
    def _(e: Engine, a: tuple) -> bool:
        raise Halt(int_arg(a[0]))

    @det("set_prolog_flag", 2)
    def _(e: Engine, a: tuple) -> bool:
        flag = atom_arg(a[0]).name
        value = deref(a[1])
        if flag == "stack_limit":
            set_memory_limit(int_arg(value))
        e.flags[flag] = value.name if type(value) is Atom else value
        return True

    @nondet("current_prolog_flag", 2)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        flags = dict(e.flags)
        flags.update({"stack_limit": memory_limit(), "bounded": "false", "max_integer": 9223372036854775807,
                      "min_integer": -9223372036854775808})
        for name, value in flags.items():
            mark = len(e.trail)
            v = Atom(value) if isinstance(value, str) else value
            if e.unify(a[0], Atom(name)) and e.unify(a[1], v):
                yield True
            e.undo_to(mark)

    @det("op", 3)
    def _(e: Engine, a: tuple) -> bool:
        priority = int_arg(a[0])
        kind = atom_arg(a[1]).name
        if not 0 <= priority <= 1200:
            raise domain_error("operator_priority", priority)
        names = to_list(a[2])
        for n in (names if names is not None else [a[2]]):
            try:
                e.ops.add(priority, kind, atom_arg(n).name)
            except ValueError:
                raise domain_error("operator_specifier", a[1]) from None
        return True

    @nondet("current_op", 3)
    def _(e: Engine, a: tuple) -> Iterator[bool]:
        for priority, kind, name in e.ops.all_ops():
            mark = len(e.trail)
            if e.unify(a[0], priority) and e.unify(a[1], Atom(kind)) and e.unify(a[2], Atom(name)):
                yield True
            e.undo_to(mark)

    @det("nb_setval", 2)
    def _(e: Engine, a: tuple) -> bool:
        e.globals[text_of(a[0])] = resolve(copy_term(a[1]))
        return True

    @det("b_setval", 2)
    def _(e: Engine, a: tuple) -> bool:
        key = text_of(a[0])
        old = e.globals.get(key)
        e.globals[key] = a[1]
        e.trail.append(lambda: e.globals.__setitem__(key, old) if old is not None else e.globals.pop(key, None))
        return True

    @det("nb_getval", 2)
    def _(e: Engine, a: tuple) -> bool:
        key = text_of(a[0])
        if key not in e.globals:
            raise existence_error("variable", Atom(key))
        return e.unify(a[1], e.globals[key])
    e.alias(("b_getval", 2), ("nb_getval", 2))

    @det("statistics", 2)
    def _(e: Engine, a: tuple) -> bool:
        what = atom_arg(a[0]).name
        ms = int(time.process_time() * 1000)
        values = {"runtime": mklist([ms, 0]), "cputime": time.process_time(),
                  "process_cputime": time.process_time(), "inferences": e.inferences,
                  "walltime": mklist([int(time.time() * 1000), 0]),
                  "real_time": mklist([int(time.time()), 0])}
        if what not in values:
            raise domain_error("statistics_key", a[0])
        return e.unify(a[1], values[what])

    det("get_time", 1)(lambda e, a: e.unify(a[0], time.time()))

    @det("$print_message", 2)
    def _(e: Engine, a: tuple) -> bool:
        kind = deref(a[0])
        if type(kind) is Atom and kind.name in ("silent", "informational"):
            return True
        from .errors_text import describe
        label = {"error": "ERROR: ", "warning": "Warning: "}.get(getattr(kind, "name", ""), "")
        e.warn(label + describe(a[1]).replace("Unhandled exception: Unknown message: ", ""))
        return True

    @det("read_term", 2)
    def _(e: Engine, a: tuple) -> bool:
        return e.unify(a[0], read_from_input(e))

    @det("declare_fluent", 1)
    def _(e: Engine, a: tuple) -> bool:
        """declare_fluent(Name/Arity) or a list: calls are answered from the
        engine's state overlay (Engine.state), not the database."""
        specs = to_list(a[0])
        for spec in (specs if specs is not None else [a[0]]):
            name, arity = pred_key(spec)
            p = e.preds.get((name, arity))
            if p is not None and p.clauses:
                raise permission_error("modify", "static_procedure", indicator(name, arity))
            e.declare_fluent(name, arity)
        return True

    e.alias(("read", 1), ("read_term", 2))
    det("garbage_collect", 0)(lambda e, a: True)

    @det("set_inference_limit", 1)
    def _(e: Engine, a: tuple) -> bool:
        e.inference_limit = int_arg(a[0])
        return True

    @det("tab", 2)
    def _(e: Engine, a: tuple) -> bool:
        e.out.write(" " * arith.evaluate(a[1]))
        return True

    @det("numbervars", 3)
    def _(e: Engine, a: tuple) -> bool:
        n = int_arg(a[1])
        for v in variables_of(a[0]):
            e.bind(v, Struct("$VAR", (n,)))
            n += 1
        return e.unify(a[2], n)


# ---------------------------------------------------------------------------
# Helpers used above.

def read_from_input(e: Engine) -> Any:
    """The next clause from the engine's input stream (stdin by default):
    lines are read until they hold a complete term; `end_of_file` at the end."""
    import sys

    from .errors import PrologSyntaxError
    from .reader import read_items
    stream = getattr(e, "input", None) or sys.stdin
    buf = ""
    while True:
        line = stream.readline()
        if not line:
            if buf.strip():
                raise PrologThrow(Struct("error", (Struct("syntax_error", (Atom("end_of_file"),)), Var())))
            return Atom("end_of_file")
        buf += line
        try:
            items = read_items(buf, "user_input", e.ops, e.flags)
        except PrologSyntaxError as exc:
            if "end of file" in exc.message:
                continue
            raise PrologThrow(Struct("error", (Struct("syntax_error", (Atom(exc.message),)), Var()))) from None
        if items:
            return items[0].term

def _dedup(items: list[Any]) -> list[Any]:
    out: list[Any] = []
    for t in items:
        if not out or compare_terms(out[-1], t) != 0:
            out.append(t)
    return out


def _user_pred(e: Engine, head: Any) -> Any:
    head = deref(head)
    if type(head) is Var:
        raise instantiation_error()
    if type(head) not in (Atom, Struct):
        raise type_error("callable", head)
    key = (head.name, len(head.args)) if type(head) is Struct else (head.name, 0)
    entry = e.table.get(key)
    if entry is not None and entry[0] != 0:
        raise permission_error("access", "private_procedure", indicator(*key))
    return e.preds.get(key)


def _body_term(clause: Any, frame: list) -> Any:
    if not clause.body:
        return TRUE
    goals = [decompile(g, frame) for g in clause.body]
    body = goals[-1]
    for g in reversed(goals[:-1]):
        body = Struct(",", (g, body))
    return body


def _spec_list(t: Any) -> list[Any]:
    t = deref(t)
    items = to_list(t)
    if items is not None:
        return items
    out = []
    while type(t) is Struct and t.name == "," and len(t.args) == 2:
        out.append(t.args[0])
        t = deref(t.args[1])
    out.append(t)
    return out


def _term_to_text(e: Engine, a: tuple, make: Any) -> bool:
    from .reader import read_term
    t = deref(a[0])
    if type(t) is not Var:
        return e.unify(a[1], make(Writer(True, e.ops).text(t)))
    text = deref(a[1])
    if type(text) is Var:
        raise instantiation_error()
    term, _ = read_term(text_of(text), ops=e.ops, flags=e.flags)
    return e.unify(t, term)


def _atom_to_term(e: Engine, a: tuple) -> bool:
    from .reader import read_term
    term, names = read_term(text_of(a[0]), ops=e.ops, flags=e.flags)
    bindings = mklist([Struct("=", (Atom(k), v)) for k, v in names.items() if k != "_"])
    return e.unify(a[1], term) and e.unify(a[2], bindings)
