"""What makes the skeleton-guided search cheap must not change what it does:
scoring a node only when the order needs it, reusing cluster copies,
memoized rests and abstractions."""
from pathlib import Path

import pytest

from recall.kb.episodes import recovery
from recall.kb.episodes.learning import abstraction
from recall.kb.episodes.recovery import RecoveryProblem, SkeletonSearch, abstraction_of, instantiate
from recall.kb.episodes.service import retrieve, situation_from_file
from recall.kb.episodes.situations import goal_of
from recall.lang.terms import variables_of

SITUATIONS = Path(__file__).parents[2] / "kb" / "situations"


@pytest.fixture(scope="module")
def store(training_store):
    return training_store


def skeleton_search(store, name, budget=2000, lazy=True):
    engine, domain, s = situation_from_file(str(SITUATIONS / f"{name}.kb"))
    episode, _ = retrieve(engine, store, s)
    problem = RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))
    bound = instantiate(engine, episode, s.failed_op, s.diagnosis)
    assert bound is not None
    return SkeletonSearch(problem, bound, s.failure, budget, lazy=lazy)


@pytest.mark.parametrize("name", ["fig4_defective_sp1", "fewer_pegs", "four_pegs"])
def test_lazy_scoring_expands_the_nodes_eager_scoring_does(store, name):
    """Scoring a node only when it reaches the front tied with another gives
    the order that scoring every node when it is made gives: the same plan,
    the same nodes expanded and generated."""
    eager = skeleton_search(store, name, lazy=False).run()
    lazy = skeleton_search(store, name).run()
    assert eager[0] is not None
    assert lazy == eager


def test_a_cluster_copy_is_reused_only_when_nothing_holds_its_variables(store):
    search = skeleton_search(store, "four_pegs")
    index = next(i for i, e in enumerate(search.start) if e.kind == "cluster")
    first = search.expand_cluster(search.start[index].cluster, False, {}, ())
    again = search.expand_cluster(search.start[index].cluster, False, {}, ())
    assert again is first                                  # nothing binds it: the same copy
    pending = search.expand_cluster(search.start[index].cluster, False, {}, first[1:])
    bound = {id(v): "x" for v in variables_of(first[0].op)}
    used = search.expand_cluster(search.start[index].cluster, False, bound, ())
    for other in (pending, used):
        mine = {id(v) for e in other for v in variables_of(e.op)}
        theirs = {id(v) for e in first for v in variables_of(e.op)}
        assert other is not first and not mine & theirs     # a copy of its own


def test_rest_keys_are_the_ones_computed_from_scratch(store):
    """The memoized key of a rest (by the values of its variables) is the
    structure computed afresh, on the rests and bindings a search meets."""
    search = skeleton_search(store, "four_pegs")
    seen = []
    original = search.rest_key

    def recording(rest, subst):
        seen.append((rest, dict(subst)))
        return original(rest, subst)

    search.rest_key = recording
    assert search.run()[0] is not None
    assert len(seen) > 50
    for rest, subst in seen:
        assert original(rest, subst) == search._rest_key(rest, subst)


def test_abstractions_are_the_taxonomy_proofs(store):
    """Every ground operation of a task: the abstraction read from the
    indexed taxonomy is abstract_operation/2's answer."""
    engine, domain, s = situation_from_file(str(SITUATIONS / "four_pegs.kb"))
    problem = RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))
    for op in problem.task.ops:
        assert abstraction_of(domain, op.op) == abstraction(engine, op.op)
    assert recovery._taxonomy(domain) is recovery._taxonomy(domain)   # read once per domain
