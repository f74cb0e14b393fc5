"""Fact shapes (lang/fact_shapes.py) against the fact reader and Lark: facts of
one generated structure with other generated leaves -- what a fact file is
-- read the same with shapes, without them, and by Lark alone; a shape
takes what the fact reader takes of its structure and nothing else."""
from __future__ import annotations

import itertools
from collections.abc import Iterator

import pytest
from hypothesis import given
from hypothesis import strategies as st

from recall.lang import fact_shapes
from recall.lang.fact_reader import read_fact
from recall.lang.fact_shapes import Shape, Shapes, template
from recall.lang.operators import STANDARD
from recall.lang.reader import read_items

from .test_fact_reader import FUZZ, fast_only, gap, item_shape, leaf, names, quoted, read_both, shape

# A structure: None is a leaf; (functor, [children]) a compound; ("[]", [children]) a list.
FUNCTORS = st.one_of(names, names, quoted("'"), st.just("'[|]'"))


def structure() -> st.SearchStrategy[object]:
    def extend(inner: st.SearchStrategy[object]) -> st.SearchStrategy[object]:
        children = st.lists(inner, min_size=1, max_size=4)
        return st.one_of(st.tuples(FUNCTORS, children), children.map(lambda c: ("[]", c)))
    top = st.tuples(st.one_of(names, names, quoted("'")), st.lists(st.recursive(st.none(), extend, max_leaves=10),
                                                                   min_size=1, max_size=5))
    return top


def leaves_of(node: object) -> int:
    return 1 if node is None else sum(leaves_of(c) for c in node[1])


def render(node: object, leaves: list[str], gaps: Iterator[str]) -> str:
    if node is None:
        return leaves.pop()
    inner = ",".join(next(gaps) + render(c, leaves, gaps) + next(gaps) for c in node[1])
    return f"[{inner}]" if node[0] == "[]" else f"{node[0]}({inner})"


# Leaves as a fact file has them, mostly plain, with the generated ones among them.
PLAIN = st.one_of(st.from_regex(r"[a-z][a-z0-9_]{0,5}", fullmatch=True),
                  st.integers(-10**6, 10**6).map(str), st.sampled_from(["1.5", "-0.25", "3.0e-2", "[]", "'a b'"]))
LEAF = st.one_of(PLAIN, PLAIN, leaf())


@st.composite
def facts_of_one_structure(draw: st.DrawFn) -> list[str]:
    node = draw(structure())
    out = []
    for _ in range(draw(st.integers(3, 6))):
        leaves = draw(st.lists(LEAF, min_size=leaves_of(node), max_size=leaves_of(node)))
        gaps = draw(st.lists(st.one_of(st.just(""), gap()), min_size=1, max_size=8))
        out.append(render(node, leaves, itertools.cycle(gaps)) + ".")
    return out


@FUZZ
@given(facts_of_one_structure())
def test_a_shape_reads_what_the_fact_reader_reads_and_nothing_else(facts):
    first = read_fact(facts[0], 0, "string")
    node = template(first[0]) if first is not None else None
    if node is None:
        return
    for text in facts[1:]:
        for escapes in (False, True):
            got = Shape(node, escapes).read(text, 0, "string")
            if got is not None:
                assert (shape(got[0], {}), got[1]) == fast_only(text), (text, escapes)


@FUZZ
@given(facts_of_one_structure(), st.lists(st.sampled_from(["\n", " ", "% c\n", "\n\n"]), min_size=6, max_size=6))
def test_a_run_of_one_structure_reads_as_lark_reads_it(facts, gaps):
    text = "".join(g + f + "\n" for g, f in zip(gaps, facts))
    fast, lark = read_both(text)
    assert fast == lark


@pytest.mark.parametrize("quoted", ["'n {i}'", "'it''s {i}'", "'l\\n{i}'", "'\\x41\\{i}'"])
def test_a_run_is_read_by_its_shape(monkeypatch, quoted):
    text = "".join(f"edge(n{i}, {quoted.format(i=i)}, {i}.5, [w{i}, x], \"s\", f([], -{i})).\n" for i in range(50))
    read = []
    original = Shape.read

    def counting(self, *args):
        got = original(self, *args)
        read.append(got is not None)
        return got
    monkeypatch.setattr(Shape, "read", counting)
    with_shapes = read_items(text, "t.pl", STANDARD.copy(), {})
    assert sum(read) >= 47                      # all but the first two (and the try that fails)
    monkeypatch.setattr(fact_shapes, "Shapes", _NoShapes)
    without = read_items(text, "t.pl", STANDARD.copy(), {})
    assert [item_shape(i) for i in with_shapes] == [item_shape(i) for i in without]


class _NoShapes(Shapes):
    def read(self, *args):
        return None


def test_what_a_shape_declines():
    node = template(read_fact("f(a, [b, c], 1).", 0, "string")[0])
    for text in ["f(a, [b, c,], 1).", "f(a, [b, c], 0x1).", "f(a, [b, c], 1.0Inf).", "f(a, [b|c], 1).",
                 "f(a, [b, c], 1e5).", "f(a (b), [c], 1).", "f(a, [b, 'c''d'], 1).", "f('\\q', [b], 1).",
                 "f(a, [b], 1_000).", "f(A, [b], 1).", "f(a, [b], 1) :- true.", "f(a, [b], 1)"]:
        assert Shape(node).read(text, 0, "string") is None, text
        assert Shape(node, True).read(text, 0, "string") is None or "''" in text, text


def test_no_shape_for_what_it_cannot_spell():
    for text in ["'f g'(a).", "f('[|]'(a, b)).", "a.", "f(" + ", ".join("x" for _ in range(200)) + ")."]:
        got = read_fact(text, 0, "string")
        assert got is not None and template(got[0]) is None, text
