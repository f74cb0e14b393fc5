"""Who shows the supervisor a recovery it cannot find itself (§3, §5:
programming by demonstration).

Every mode answers `demonstrate(request)` with a `Demonstration` -- the task
operations of a recovery -- or None:

* `ScriptedDemonstrator`: demonstrations read from .kb files (kb/episodes/demonstrations.py);
* `PlannerDemonstrator`: recall's complete unguided recovery search plays the
  expert (speed-up learning: its plan is learned like a demonstration);
* `NoDemonstrator`: nobody; the failure is unrecoverable.

An interactive operator (the `ask` mode of `recall supervise`, in repl/)
dispatches each step itself through `request.try_step` as the person types
it, and answers with `executed=True`.

Another cell on the same store may learn the failure's family while the
demonstration is awaited (a fleet; kb.episodes.store_watch). A demonstrator
that waits long -- a person -- looks with `request.arrived(0)` while it
waits; when an episode came, it calls `request.use_arrived()`, and when
that is True (the supervisor retrieved it and has a recovery) it returns
None at once: the supervisor recovers with that episode. `arrived` says
nothing once a step was dispatched (the cell is no longer in the failure
state the episode would be adapted to): the demonstration goes on. The
file and planner demonstrators do not look while they work; the supervisor
looks before it asks them and after one that gave nothing.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

from recall.kb.episodes.demonstrations import DemonstrationBook
from recall.kb.episodes.recovery import DEFAULT_BUDGET, plan_recovery
from recall.kb.planning.planner import Domain
from recall.kb.state import State


@dataclass
class StepOutcome:
    """What became of one step an operator typed."""

    ok: bool               # it applied and ran on the cell without a failure left unrecovered
    message: str           # the first failing condition, or what the cell did
    moved: bool = False    # the cell was dispatched


@dataclass
class DemonstrationRequest:
    """A failure the operator is asked to recover from."""

    domain: Domain
    failed_op: Any
    diagnosis: Any                  # kb.diagnosis.diagnoser.Diagnosis
    failure: State
    expected: State
    replaced_types: set[Any]
    depth: int
    try_step: Callable[[str], StepOutcome] | None = None     # dispatch one typed step (interactive modes)
    goal_reached: Callable[[], tuple[bool, str]] | None = None
    snapshot: Callable[[], dict[str, Any]] | None = None
    belief: Callable[[], State] | None = None
    notes: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)        # demonstrations skipped (a condition out of memory)
    no_recovery: str | None = None  # set by a demonstrator that proved no recovery exists: why
    executed: list[Any] = field(default_factory=list)         # the steps dispatched through try_step
    # another cell's episode of the failure's family since the request was
    # made: its id (waiting up to the seconds given; 0 only looks), None
    # when none came; None itself when there is no store to watch
    arrived: Callable[[float], int | None] | None = None
    use_arrived: Callable[[], bool] | None = None    # retrieve it: True when the supervisor now has a recovery


@dataclass
class Demonstration:
    steps: list[Any]               # ground task operations (terms or texts)
    by: str                        # "operator" or "planner"
    executed: bool = False         # already dispatched through request.try_step
    source: str = ""
    seconds: float = 0.0


class Demonstrator(Protocol):
    name: str

    def demonstrate(self, request: DemonstrationRequest) -> Demonstration | None: ...


class NoDemonstrator:
    """Nobody to ask: an unrecoverable failure stops the run."""

    name = "none"

    def demonstrate(self, request: DemonstrationRequest) -> Demonstration | None:
        return None


class ScriptedDemonstrator:
    """Demonstrations from files, keyed by failed-op and diagnosis templates."""

    name = "file"

    def __init__(self, book: DemonstrationBook) -> None:
        self.book = book

    def demonstrate(self, request: DemonstrationRequest) -> Demonstration | None:
        shown = self.book.show(request.domain, request.failure, request.failed_op, request.diagnosis.term,
                               request.expected, request.replaced_types, warnings=request.warnings)
        if shown is None:
            request.notes.append("the operator gave no recovery: " + self.book.why_none(
                request.domain, request.failure, request.failed_op, request.diagnosis.term, request.expected,
                request.replaced_types))
            return None
        return Demonstration(shown.steps, "operator", source=f"{shown.source}:{shown.name}")


class PlannerDemonstrator:
    """The complete unguided recovery search as the expert."""

    name = "planner"

    def __init__(self, budget: int = DEFAULT_BUDGET) -> None:
        self.budget = budget

    def demonstrate(self, request: DemonstrationRequest) -> Demonstration | None:
        r = plan_recovery(request.domain, request.failure, request.failed_op, request.diagnosis.term,
                          request.expected, guided=False, budget=self.budget,
                          replaced_types=request.replaced_types)
        if not r.solved:
            if r.unsolvable:
                request.no_recovery = r.reason or "the planner proved that no recovery exists"
            else:
                request.notes.append(r.reason or "the planner found no recovery")
            return None
        return Demonstration([s.op for s in r.steps], "planner", source="planner", seconds=r.seconds)
