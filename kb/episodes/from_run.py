"""An episode from a recovery executed on the cell.

Learning (kb/episodes/learning.py) takes a failure situation; a supervised run has no
situation file, only the believed states it kept. This adapter makes the
situation from them -- the state before the failed operation, the failure
state the diagnosis gave, the state the plan expected -- and stores the
episode the demonstration yields.
"""
from __future__ import annotations

from typing import Any

from recall.kb.episodes.learning import Episode
from recall.kb.episodes.service import learn_and_store
from recall.kb.episodes.situations import Situation
from recall.kb.planning.planner import Domain
from recall.kb.state import State
from recall.lang import writeq


def situation_of(problem: str, failed_op: Any, diagnosis: Any, before: State, failure: State, expected: State,
                 steps: list[Any], delete: list[Any], add: list[Any], source: str) -> Situation:
    return Situation(f"supervised:{writeq(failed_op)}", problem, diagnosis, failed_op, [], list(steps),
                     before, failure, expected, list(delete), list(add), source)


def learn_recovery(domain: Domain, store: Any, situation: Situation) -> tuple[Episode, int]:
    """Generalize, abstract, cluster and store the situation's demonstration."""
    return learn_and_store(domain, situation, store)
