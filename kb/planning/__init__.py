"""The planning wing: the domain read from the kb, its ground task, the
searches over it, the admissible estimates, and PDDL for other planners.

  planner      Domain, the nominal plan of a problem, plan validation
  grounding    the ground task of one initial state (relaxed reachability)
  task         ground operations over compact (bitset) states
  task_cache   ground tasks kept on disk, one family per set of deferred facts
  search       best-first and depth-first search over a ground task
  estimates    the admissible estimates of the work left; which fluent plays which role
  pddl         the domain and problems as PDDL, plans read back
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from recall.kb import wing_door

if TYPE_CHECKING:
    from recall.kb.planning.estimates import fluent_for
    from recall.kb.planning.grounding import FRESH_PREFIX, Grounder
    from recall.kb.planning.pddl import plan_from_pddl, write_pddl
    from recall.kb.planning.planner import (
        Domain,
        PlanningError,
        PlanResult,
        Replay,
        Step,
        StepCheck,
        Validation,
        astar,
        default_problem,
        depth_first,
        domain_for,
        known_problems,
        plan_problem,
        plan_search,
        problem_names,
        problem_of,
        validate,
    )
    from recall.kb.planning.search import SearchResult, best_first
    from recall.kb.planning.task import GroundingError, GroundTask

_ENTRIES = {
    "fluent_for": "estimates",
    "Domain": "planner",
    "Replay": "planner",
    "PlanResult": "planner",
    "PlanningError": "planner",
    "Step": "planner",
    "StepCheck": "planner",
    "Validation": "planner",
    "astar": "planner",
    "default_problem": "planner",
    "depth_first": "planner",
    "domain_for": "planner",
    "plan_problem": "planner",
    "known_problems": "planner",
    "problem_names": "planner",
    "problem_of": "planner",
    "plan_search": "planner",
    "validate": "planner",
    "FRESH_PREFIX": "grounding",
    "Grounder": "grounding",
    "GroundTask": "task",
    "GroundingError": "task",
    "SearchResult": "search",
    "best_first": "search",
    "plan_from_pddl": "pddl",
    "write_pddl": "pddl",
}
__all__ = [
    "fluent_for",
    "Domain",
    "Replay",
    "FRESH_PREFIX",
    "GroundTask",
    "Grounder",
    "GroundingError",
    "PlanResult",
    "PlanningError",
    "SearchResult",
    "Step",
    "StepCheck",
    "Validation",
    "astar",
    "best_first",
    "default_problem",
    "depth_first",
    "domain_for",
    "plan_from_pddl",
    "plan_problem",
    "known_problems",
    "problem_names",
    "problem_of",
    "plan_search",
    "validate",
    "write_pddl",
]
__getattr__, __dir__ = wing_door(__name__, _ENTRIES)
