"""Recovery from stored episodes, for the supervisor: the skeletons of the few
best-matching episodes tried in turn before any unguided search.

A store accumulates several episodes under keys that unify with one failure
(a family met in other situations). The most specific, newest first, each
skeleton gets the guided search's small node share (kb.recovery's
GUIDED_NODES); the first plan found is the recovery, recovered from that
episode. Only when no skeleton leads there does the supervisor fall back on
the complete search (`kb.recovery.plan_recovery` unguided), which also says
when no recovery exists.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from recall.kb.episodes.learning import Episode, episode_from_stored
from recall.kb.episodes.recovery import GUIDED_NODES, RecoveryProblem, SkeletonSearch, instantiate
from recall.kb.planning.planner import Domain, Step, step_of
from recall.kb.planning.search import gc_paused
from recall.kb.state import State

CANDIDATES = 4


@dataclass
class EpisodeRecovery:
    steps: list[Step]
    episode: int
    tried: int
    expanded: int


def candidate_episodes(domain: Domain, store: Any, failed_op: Any, diagnosis: Any,
                       limit: int = CANDIDATES) -> list[tuple[int, Episode]]:
    """(id, episode) of the stored episodes whose key unifies with the failure,
    most specific and newest first."""
    e = domain.engine
    out = []
    for found in store.candidates(failed_op, diagnosis):
        mark = len(e.trail)
        try:
            if e.unify(found.fop, failed_op) and e.unify(found.fdg, diagnosis):
                out.append((found.id, episode_from_stored(found.fop, found.fdg, found.skeleton, found.details)))
        finally:
            e.undo_to(mark)
        if len(out) >= limit:
            break
    return out


def recover_from_episodes(domain: Domain, store: Any, failure: State, failed_op: Any, diagnosis: Any,
                          expected: State, replaced: set[Any]) -> EpisodeRecovery | None | bool:
    """The recovery the first fitting skeleton leads to; None when no episode
    matches the failure at all, False when episodes match but none leads there."""
    candidates = candidate_episodes(domain, store, failed_op, diagnosis)
    if not candidates:
        return None
    expanded = 0
    with gc_paused():
        problem = RecoveryProblem(domain, failure, expected, replaced)
        h0 = problem.estimate(problem.start)
        if h0 is None:
            return False
        share = GUIDED_NODES[0] + GUIDED_NODES[1] * int(h0)
        for k, (eid, episode) in enumerate(candidates, 1):
            bound = instantiate(domain.engine, episode, failed_op, diagnosis)
            if bound is None:
                continue
            path, n, _ = SkeletonSearch(problem, bound, failure, share).run()
            expanded += n
            if path is not None:
                return EpisodeRecovery([step_of(problem.task.ops[i]) for i in path], eid, k, expanded)
    return False
