"""No builtin lets a Python exception out, whatever its arguments.

Every predicate registered in Python (the builtin families, frames, consult)
is called with arguments of every type -- atoms (special ones too), small,
negative and big integers, floats including inf and nan, strings, unbound
variables, proper and partial lists, compounds, stream terms -- under an
inference limit. The only ways out are success, failure, a Prolog error
(catchable), the inference limit, or halt/0,1.
"""
from __future__ import annotations

import io
import math
import random

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.lang import Engine, Halt, InferenceLimitExceeded, PrologError
from recall.lang.dispatch import K_DET, K_NONDET
from recall.lang.streams import table
from recall.lang.terms import NIL, Atom, PString, Struct, Var, mklist

ATOMS = ["a", "foo", "", "[]", "a b", "ABC", "user_input", "user_output", "user_error", "end_of_file",
         "read", "write", "append", "true", "fail", "error", "text", "binary", "atom", "codes", "@<",
         "+", "-", ",", "|", "{}", "xfx", "fy", "unknown", "double_quotes", "debug", "inf", "nan",
         "runtime", "alpha", "to_lower", "bounded", "é", "\n"]
INTS = [0, 1, -1, 2, 3, 10, 97, 255, 256, -2, 1114111, 1114112, 2 ** 31, 2 ** 64, -(2 ** 70), 10 ** 30]
FLOATS = [0.0, -0.0, 1.5, -2.5, 1e308, math.inf, -math.inf, math.nan, 1e-300]
STRINGS = ["", "abc", "a. b", "foo(X, Y)", "~w~a~d~t~|~*c~e~s", "0x1F", " 12", "[1,2|T]", "'unterminated"]


def _atom(name: str) -> Atom:
    return NIL if name == "[]" else Atom(name)


def pool_term(rng: random.Random, depth: int = 0) -> object:
    kind = rng.randrange(12 if depth < 2 else 6)
    if kind == 0:
        return _atom(rng.choice(ATOMS))
    if kind == 1:
        return rng.choice(INTS)
    if kind == 2:
        return rng.choice(FLOATS)
    if kind == 3:
        return PString(rng.choice(STRINGS))
    if kind in (4, 5):
        return Var()
    if kind == 6:
        return mklist([pool_term(rng, depth + 1) for _ in range(rng.randrange(4))])
    if kind == 7:
        return mklist([pool_term(rng, depth + 1) for _ in range(rng.randrange(3))], Var())
    if kind == 8:
        return mklist([Atom(c) for c in rng.choice(["abc", "12", "0'a", "-3.5e2"])])
    if kind == 9:
        return Struct("$stream", (rng.choice([0, 1, 2, 3, 99, -1]),))
    if kind == 10:
        return mklist([rng.choice([97, 0, -1, 1114112, 2 ** 64, 48])])
    name = rng.choice(["f", "/", "-", "+", ":-", ",", ";", "->", "error", "=", "alias", "type", "quoted",
                       "max_depth", "atom", "string", "codes", "variable_names", "eof_action", "$VAR", "."])
    arity = rng.randrange(1, 4)
    return Struct(name, tuple(pool_term(rng, depth + 1) for _ in range(arity)))


def _engine() -> Engine:
    e = Engine()
    e.warn = lambda msg: None
    return e


def _keys(e: Engine) -> list[tuple[str, int]]:
    return sorted(k for k, (kind, _) in e.table.items() if kind in (K_DET, K_NONDET))


class Harness:
    """One engine, its changeable state put back before every call."""

    def __init__(self) -> None:
        self.e = _engine()
        self.ops = self.e.ops.copy()
        self.flags = dict(self.e.flags)

    def call(self, key: tuple[str, int], args: tuple) -> None:
        e = self.e
        e.ops = self.ops.copy()
        e.flags = dict(self.flags)
        e.out = io.StringIO()
        e.input = io.StringIO("foo(X). 'bar'. \"s\". 0'c.\n")
        streams = table(e)
        streams.current_input, streams.current_output = streams.user_input, streams.user_output
        e.inference_limit = 20_000
        goal = Struct(key[0], args) if args else Atom(key[0])
        try:
            for n, _ in enumerate(e.run(goal)):
                if n >= 2:
                    break
        except (PrologError, InferenceLimitExceeded, Halt):
            pass


@pytest.fixture(scope="module")
def harness() -> Harness:
    return Harness()


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)     # open/3,4 and consult/1 see only this directory


def test_every_builtin_with_arguments_of_every_type(harness):
    """A fixed sweep: 100 argument tuples for each registered builtin."""
    rng = random.Random(13)
    keys = _keys(harness.e)
    assert len(keys) > 150
    for key in keys:
        for _ in range(100):
            harness.call(key, tuple(pool_term(rng) for _ in range(key[1])))


terms = st.recursive(
    st.one_of(st.sampled_from(ATOMS).map(_atom), st.sampled_from(INTS), st.integers(), st.sampled_from(FLOATS),
              st.floats(allow_nan=True), st.text(max_size=6).map(PString), st.builds(Var),
              st.sampled_from([0, 1, 2, 7]).map(lambda n: Struct("$stream", (n,)))),
    lambda inner: st.one_of(
        st.lists(inner, max_size=4).map(mklist),
        st.tuples(st.lists(inner, max_size=3), st.builds(Var)).map(lambda p: mklist(p[0], p[1])),
        st.tuples(st.sampled_from(["f", "-", "+", "/", ",", "=", "$VAR", "alias", "quoted"]),
                  st.lists(inner, min_size=1, max_size=3)).map(lambda p: Struct(p[0], tuple(p[1])))),
    max_leaves=8)

_KEYS = _keys(_engine())


@settings(max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(_KEYS), data=st.data())
def test_random_arguments_never_raise_a_python_exception(harness, key, data):
    args = tuple(data.draw(terms) for _ in range(key[1]))
    harness.call(key, args)


def test_a_python_error_in_a_builtin_is_a_catchable_system_error():
    e = _engine()

    @e.det("broken", 1)
    def _broken(e, a):
        return {}[a]

    def gen(e, a):
        yield True
        raise ValueError("on backtracking")
    e.nondet("broken_gen", 0)(gen)
    sol = e.once_text("catch(broken(x), error(E, C), true)")
    assert sol["E"].name == "system_error" and "KeyError" in sol["E"].args[0].name
    assert sol["C"].args[0] == Struct("/", (Atom("broken"), 1))
    sol = e.once_text("catch((broken_gen, fail), error(E, context(P, _)), true)")
    assert sol["E"].name == "system_error" and sol["P"] == Struct("/", (Atom("broken_gen"), 0))

    def not_a_generator(e, a):
        raise TypeError("raised before any solution")
    e.nondet("broken_iter", 0)(not_a_generator)
    sol = e.once_text("catch(broken_iter, error(E, context(P, _)), true)")
    assert sol["E"].name == "system_error" and sol["P"] == Struct("/", (Atom("broken_iter"), 0))


def test_division_by_zero_in_python_is_an_evaluation_error():
    e = _engine()

    @e.det("divide", 2)
    def _divide(e, a):
        return e.unify(a[1], 1 // a[0])
    assert e.once_text("catch(divide(0, _), error(E, _), true)")["E"] == \
        Struct("evaluation_error", (Atom("zero_divisor"),))
