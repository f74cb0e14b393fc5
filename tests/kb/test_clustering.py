"""Logarithmic clustering: pattern equality a)-c) and K = log2 R clusters."""
import math

import pytest

from recall.kb.episodes.clustering import Cluster, Step, cluster, same_pattern, skeleton_from_term, skeleton_term
from recall.lang.terms import Atom, Struct, Var
from recall.lang.writer import writeq


def op(name, *args):
    return Struct(name, tuple(args))


def key():
    return {"SP1": Var(), "CB1": Var(), "OSP": Var(), "OCB": Var()}


def disassembly_run(k, r, features_of=lambda i, obj, comp: []):
    steps = []
    for i in range(r):
        obj, comp = Var(), Var()
        feats = features_of(i, obj, comp)
        steps += [Step(op("disassemble", obj, comp), feats), Step(op("place", obj), [])]
    return steps


def test_pattern_equality_conditions():
    k = key()
    ids = {id(v) for v in k.values()}
    a, b, c, d = Var(), Var(), Var(), Var()
    assert same_pattern([Step(op("pick", a)), Step(op("assemble", a, b))],
                        [Step(op("pick", c)), Step(op("assemble", c, d))], ids)
    # (a) names and order
    assert not same_pattern([Step(op("pick", a))], [Step(op("place", c))], ids)
    # (b) a key entity must be the same and in the same role
    assert not same_pattern([Step(op("assemble", a, k["SP1"]))], [Step(op("assemble", c, d))], ids)
    assert same_pattern([Step(op("assemble", a, k["SP1"]))], [Step(op("assemble", c, k["SP1"]))], ids)
    # (c) one-to-one correspondence of the other variables
    assert not same_pattern([Step(op("f", a, a))], [Step(op("f", c, d))], ids)


@pytest.mark.parametrize("r", [1, 2, 4, 8])
def test_number_of_clusters_is_at_least_log2_r(r):
    k = key()
    ids = {id(v) for v in k.values()}
    # each repetition has its own feature so that splits have something to go by
    steps = [Step(op("place", k["OCB"]))] + disassembly_run(
        k, r, lambda i, obj, comp: [op("in_contact_with", comp, k["SP1"]), op("position", comp, i % 3)])
    items = cluster(steps, ids)
    clusters = [x for x in items if isinstance(x, Cluster)]
    if r == 1:
        assert clusters == [] and len(items) == 3
    else:
        assert len(clusters) >= math.log2(r)
        assert sum(c.repetitions for c in clusters) == r
        for c in clusters:
            assert "in_contact_with(" in writeq(Struct("f", tuple(c.features)))   # the common feature stays


def test_fig7_shape_from_fig5_abstract_plan():
    k = key()
    ids = {id(v) for v in k.values()}
    p1, p2, g1, g2, new = Var(), Var(), Var(), Var(), Var()
    f = lambda o, c: [op("assemble_after", c, k["SP1"]), op("assemble_before", c, k["CB1"])]
    abstract = [Step(op("place", k["OCB"])),
                Step(op("disassemble", p1, g2), f(p1, g2)), Step(op("place", p1)),
                Step(op("disassemble", p2, g1), f(p2, g1)), Step(op("place", p2)),
                Step(op("disassemble", k["OSP"], k["SP1"])), Step(op("place", k["OSP"])),
                Step(op("pick", new), [op("object_type", new, Atom("side_plate"))]),
                Step(op("assemble", new, k["SP1"]), [op("object_type", new, Atom("side_plate"))]),
                Step(op("pick", p1)), Step(op("assemble", p1, g2), f(p1, g2)),
                Step(op("pick", p2)), Step(op("assemble", p2, g1), f(p2, g1)),
                Step(op("pick", k["OCB"])), Step(op("assemble", k["OCB"], k["CB1"]))]
    items = cluster(abstract, ids)
    kinds = ["C" if isinstance(x, Cluster) else "S" for x in items]
    assert kinds == ["S", "C", "S", "S", "S", "S", "C", "S", "S"]      # nine steps, Fig. 7
    back = skeleton_from_term(skeleton_term(items))
    assert ["C" if isinstance(x, Cluster) else "S" for x in back] == kinds
