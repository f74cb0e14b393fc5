"""The execution supervisor: dispatch, monitor, diagnose, recover, learn (§1.1,
§2.2, §5; DESIGN.md §7).

    plan -> dispatch each task op (its frame's get_op_expansion) -> the cell
         -> monitor every elementary op; belief vs presence sensors after each task op
         -> on a deviation: diagnose from the readings -> failure state
         -> retrieve an episode by (failed op, diagnosis) -> guided recovery search
         -> none, or no plan: ask the operator (a demonstration, or the planner as expert);
            an episode of the family another cell stores meanwhile ends the wait
            (kb.episodes.store_watch; the request's arrived/use_arrived)
         -> execute the recovery on the cell, monitored (a failure during it is
            handled the same way, nested up to `max_depth`)
         -> learn the demonstrated recovery as an episode
         -> continue the nominal plan where it still applies, else replan to the goal

The supervisor decides from readings only: the monitor's expectations, the
learned diagnosis and the belief-vs-sensors check. The cell is passed in
(duck-typed on `sim.protocol.CellProtocol`); faults it injects never reach
this module. A failure record keeps the dispatch number of its operation
(`task_index`) so that a caller holding the cell's own log can score it.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from recall.kb.diagnosis.diagnoser import Diagnoser, Diagnosis
from recall.kb.diagnosis.dispatch import Dispatcher
from recall.kb.diagnosis.monitoring import FailureEvent, Monitor, knowledge_engine, op_text
from recall.kb.episodes.failure_classes import taxonomy as failure_taxonomy
from recall.kb.episodes.from_run import learn_recovery, situation_of
from recall.kb.episodes.recovery import DEFAULT_BUDGET, DEFAULT_ORDER, operator_classes, plan_recovery
from recall.kb.episodes.situations import GoalVocabulary, RecoveryGoal
from recall.kb.episodes.store import RETIRE_AFTER, StoreError
from recall.kb.episodes.store_claims import default_claim_wait
from recall.kb.episodes.store_watch import FamilyWatch
from recall.kb.operators import facts_of
from recall.kb.planning.estimates import fluent_for
from recall.kb.planning.grounding import FRESH_PREFIX, next_fresh
from recall.kb.planning.planner import Domain, Step, default_problem, domain_for, parse_op, plan_search, problem_of
from recall.kb.state import State
from recall.kb.supervision.belief_frames import BeliefFrames
from recall.kb.supervision.demonstrators import (
    Demonstration,
    DemonstrationRequest,
    Demonstrator,
    NoDemonstrator,
    StepOutcome,
)
from recall.kb.supervision.operation_frames import OperationFrames, operator_frames
from recall.lang import Engine, RecallError, writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve, to_list

Progress = Callable[[dict[str, Any]], None]
MAX_DEPTH = 3            # nested failures: a failure during the recovery of a failure during ...
MAX_FAILURES = 25        # per product: beyond this the run is stopped as unrecoverable
MAX_REPLANS = 3          # per recovery: the rest replanned after a nested failure changed the state
# who recovered a failure: a stored episode; a person or a demonstration file
# ("operator"); the planner playing the expert (--operator planner); recall's
# complete search with no expert, after the matching episodes' skeletons did
# not lead there ("search"); nobody
RECOVERED_BY = ("episode", "operator", "planner", "search", "none")
REPEATED = "the same failure again right after its recovery"
PLAN_CACHE = 64          # nominal plans kept per domain, by state
SUSPECT_NODES = 2000     # a loose part taken up: a few steps (put down, tools, pick), breadth first


class SupervisorError(RecallError):
    """A plan or a problem the supervisor cannot start from."""


@dataclass
class FailureRecord:
    """One failure seen by the supervisor and what became of it."""

    op: str                          # the failed task operation
    task_index: int                  # its dispatch number on the cell
    elementary: str                  # the elementary op whose reading deviated ('belief': the sensors after it)
    expectation: str                 # the first deviation
    diagnosis: str
    diagnosis_class: str
    confidence: float
    depth: int                       # 0: a nominal operation; 1: during a recovery; ...
    recovered_by: str = "none"
    episode: int | None = None       # the stored episode that guided the recovery
    recovery_plan: list[str] = field(default_factory=list)
    recovery_seconds: float = 0.0     # from the failure to the cell recovered (its motions included)
    planning_seconds: float = 0.0     # from the diagnosis to the recovery's steps, before any of them ran
    learned_episode: int | None = None
    belief_matches_sensors: bool | None = None     # after the recovery
    demonstrated: bool = False       # an operator (or the planner as expert) was asked and answered
    message: str = ""
    truth: list[str] = field(default_factory=list)  # the injected faults, for scoring (set by the caller)
    warnings: list[str] = field(default_factory=list)   # stored episodes, demonstrations skipped, and why
    store_error: str | None = None   # the recovery was to be learned, but the store refused the episode
    given_up: list[str] = field(default_factory=list)   # objects the recovery gave up (given_up_when_unrecovered/2)
    retrieved_by: str | None = None  # the episode was found by its "key" or by the failure "taxonomy"
    learned_elsewhere: bool = False  # its episode was stored by another supervisor while this one looked
    waited_seconds: float = 0.0      # waited for another supervisor's demonstration of the family (claimed there)
    diagnosis_classes: list[str] = field(default_factory=list)   # the diagnosis' leaf and classes (failure taxonomy)
    tried: list[int] = field(default_factory=list)     # the stored episodes whose skeletons were tried (until recorded)

    def to_json(self) -> dict[str, Any]:
        return {"op": self.op, "elementary": self.elementary, "expectation": self.expectation,
                "diagnosis": self.diagnosis, "diagnosis_class": self.diagnosis_class,
                "confidence": round(self.confidence, 3), "truth": self.truth, "depth": self.depth,
                "recovered_by": self.recovered_by, "episode": self.episode, "recovery_plan": self.recovery_plan,
                "recovery_seconds": round(self.recovery_seconds, 4),
                "planning_seconds": round(self.planning_seconds, 4), "learned_episode": self.learned_episode,
                "belief_matches_sensors": self.belief_matches_sensors, "message": self.message,
                "task_index": self.task_index, "demonstrated": self.demonstrated, "warnings": self.warnings,
                "store_error": self.store_error, "given_up": self.given_up, "retrieved_by": self.retrieved_by,
                "learned_elsewhere": self.learned_elsewhere, "waited_seconds": round(self.waited_seconds, 3),
                "diagnosis_classes": self.diagnosis_classes}


@dataclass
class SupervisionResult:
    problem: str
    completed: bool                  # every mate sensor on at the end
    ops_executed: int
    failures: list[FailureRecord]
    belief_matches_sensors: bool     # at the end and after every recovery
    wall_seconds: float
    physics_seconds: float           # wall time inside the cell's elementary operations
    sim_seconds: float
    stopped: str | None = None       # why the run stopped short, if it did
    no_recovery: bool = False        # stopped because no recovery exists
    replans: int = 0
    demon_errors: list[str] = field(default_factory=list)   # demons that raised (the run went on)
    store_lost: str | None = None    # stopped because the episode store could not be read for a retrieval

    @property
    def overhead(self) -> float:
        """The share of the wall time not spent in the cell's physics."""
        return 1.0 - self.physics_seconds / self.wall_seconds if self.wall_seconds > 0 else 0.0

    @property
    def interventions(self) -> int:
        """Failures for which an operator (or the planner as expert) was asked."""
        return sum(f.demonstrated for f in self.failures)

    def to_json(self) -> dict[str, Any]:
        return {"problem": self.problem, "completed": self.completed, "ops_executed": self.ops_executed,
                "failures": [f.to_json() for f in self.failures],
                "belief_matches_sensors": self.belief_matches_sensors,
                "wall_seconds": round(self.wall_seconds, 4), "physics_seconds": round(self.physics_seconds, 4),
                "sim_seconds": round(self.sim_seconds, 4), "stopped": self.stopped, "replans": self.replans,
                "demon_errors": self.demon_errors, "store_lost": self.store_lost}


MAINTENANCE_FILE = "maintenance.kb"


def supervisor_engine(engine: Engine | None = None) -> Engine:
    """The shipped kb with the episode, monitoring, diagnosis and maintenance
    knowledge (load before the engine's planning domain is first made)."""
    from recall.kb import KB_DIR
    if engine is None:
        from recall.kb.episodes.service import episode_engine
        engine = episode_engine()
    engine = knowledge_engine(engine)
    if ("maintenance_expansion", 2) not in engine.preds:
        engine.consult_file(str(KB_DIR / MAINTENANCE_FILE))
    return engine


class Supervisor:
    """Runs one product on a cell to completion, recovering from failures."""

    def __init__(self, cell: Any, *, engine: Engine | None = None, store: Any = None,
                 demonstrator: Demonstrator | None = None, problem: str | None = None, max_depth: int = MAX_DEPTH,
                 budget: int = DEFAULT_BUDGET, progress: Progress | None = None,
                 monitor: Monitor | None = None, diagnoser: Diagnoser | None = None,
                 order: str = DEFAULT_ORDER, heuristic: str = "kb", claim_wait: float | None = None) -> None:
        self.engine = supervisor_engine(engine)
        self.domain: Domain = domain_for(self.engine)
        self.monitor = monitor or Monitor(self.engine)
        self.diagnoser = diagnoser or Diagnoser(self.engine, monitor=self.monitor)
        self.cell = cell
        self.store = store
        self.demonstrator: Demonstrator = demonstrator or NoDemonstrator()
        self.problem = problem or default_problem(self.engine)
        self.max_depth = max_depth
        self.order = order                # the guided search's node order (episodes.recovery.ORDERS)
        self.heuristic = heuristic        # the recovery searches' estimate (planning.heuristics.HEURISTICS)
        self.budget = budget
        self.progress = progress
        self.vocab = GoalVocabulary.of(self.engine)
        self.first_classes = {writeq(c) for (c,) in facts_of(self.engine, "recovery_runs_first", None)}
        self.init, self.goal = problem_of(self.engine, self.domain, self.problem)
        self.demon_errors: list[str] = []
        # operations and beliefs as frames (kb/operation_frames.kb): the
        # dispatcher expands through send/3, demons see every change
        self.frames = OperationFrames(self.engine, operator_frames(self.domain), self._demon_error)
        self.dispatch = Dispatcher(self.domain, self.monitor, cell, self.init, frames=self.frames,
                                   beliefs=BeliefFrames(self.engine, self._demon_error))
        self.dispatch.state = self.init
        self.failures: list[FailureRecord] = []
        self.belief_ok = True
        self.replans = 0
        self.stopped: str | None = None
        self.no_recovery = False
        self.store_lost: str | None = None    # the store could not be read for a retrieval: why
        self._current: tuple[FailureRecord, Diagnosis] | None = None   # the failure being recovered
        self._prepared: tuple[list[Any], dict[int, tuple[frozenset, Step]]] | None = None
        # the part types the recoveries nested in the running one replaced
        # (their stock consumed, their unusable objects left behind): the
        # running one's goal no longer wants that stock back
        self._nested_types: set[Any] = set()
        self._moved: set[Any] = set()     # loose parts moved as suspects of an obstruction (move_suspects)
        self.claim_wait = default_claim_wait() if claim_wait is None else claim_wait
        self._claimed: list[tuple[Any, Any]] = []   # the families whose demonstration this one claimed, in order

    # -- the nominal plan -------------------------------------------------------------
    def nominal_plan(self, plan: list[Any] | None = None) -> list[Any]:
        """The plan to run: the given one (terms or texts, checked step by
        step from the initial state; a prefix is completed to the goal by the
        nominal planner) or the nominal planner's."""
        checked: dict[int, tuple[frozenset, Step]] = {}
        state = self.init
        if plan is None:
            r = self.search(self.init)
            if not r.steps:
                raise SupervisorError(f"the nominal planner found no plan for {self.problem}")
            ops = [s.op for s in r.steps]
            for op, step in zip(ops, r.steps):
                checked[id(op)] = (state.facts, step)
                state = self.domain.apply(state, step)
            self._prepared = (ops, checked)
            return ops
        ops: list[Any] = []

        def parsed() -> Iterator[Any]:
            # parsed one at a time as the replay checks them: a bad op is
            # reported before the ops after it are parsed
            for op in plan:
                ops.append(parse_op(op, self.engine) if isinstance(op, str) else op)
                yield ops[-1]

        run = self.domain.replay(state, parsed())
        if not run.ok:
            raise SupervisorError(f"plan step {run.failed_at + 1} {writeq(run.failed_op)}: {run.check.message}")
        for op, before, step in zip(ops, run.states, run.steps):
            checked[id(op)] = (before.facts, step)
        state = run.state
        if not self.domain.goal_holds(state, self.goal):
            r = self.search(state)
            if not r.steps:
                raise SupervisorError(f"no plan completes the given {len(ops)} operations to the goal of {self.problem}")
            for step in r.steps:
                ops.append(step.op)
                checked[id(step.op)] = (state.facts, step)
                state = self.domain.apply(state, step)
        self._prepared = (ops, checked)
        return ops

    def check(self, op: Any) -> tuple[Any, Step | None]:
        """Does `op` apply in the believed state? The check made when the plan
        was made is reused while the belief is the state it was made in."""
        hit = self._prepared[1].get(id(op)) if self._prepared else None
        if hit is not None and hit[0] == self.dispatch.state.facts:
            return None, hit[1]
        check, step = self.domain.check_step(self.dispatch.state, op)
        return check, step if check.ok else None

    def rename_fresh(self, ops: list[Any], i: int, name: Any) -> bool:
        """The rest of the plan names a new object with a name a recovery has
        used meanwhile: give it another new name (names of objects still to be
        made are arbitrary)."""
        if type(name) is not Atom:
            return False
        k = max(next_fresh(self.dispatch.state.facts), next_fresh(ops[i:]))
        new = Atom(f"{FRESH_PREFIX}{k}")
        ops[i:] = [rename(op, name, new) for op in ops[i:]]
        return True

    def search(self, state: State) -> Any:
        """The nominal planner's plan from `state` to the goal (A*; the same
        state gets the same plan, so it is kept per domain and state)."""
        key = (state.facts, writeq(self.goal))
        cache = self.domain.nominal_plans
        hit = cache.get(key)
        if hit is None:
            if len(cache) > PLAN_CACHE:
                cache.clear()
            hit = cache[key] = plan_search(self.domain, state, self.goal, "astar")
        return hit

    def replan(self) -> list[Any] | None:
        """A plan from the believed state to the problem's goal."""
        self.replans += 1
        self._emit("replan", state_facts=len(self.dispatch.state))
        r = self.search(self.dispatch.state)
        if not r.steps and not self.domain.goal_holds(self.dispatch.state, self.goal):
            return None
        return [s.op for s in r.steps]

    def dead_end(self, state: State) -> str | None:
        """Why the kb's estimate finds no plan from `state` to the goal (a
        part type short with no feeder), or None when it sees none."""
        if not self.domain.has_estimate:
            return None
        task = self.domain.task(state, self.goal)
        estimate = self.domain.estimator(task, self.goal, "kb")
        if estimate(task.bits(state)) is not None:
            return None
        return getattr(estimate, "reason", None) or "the goal is unreachable"

    def run(self, plan: list[Any] | None = None) -> SupervisionResult:
        """Supervise the product to the end; `plan` as for nominal_plan (or
        what it returned)."""
        t0 = time.perf_counter()
        sim0 = self.cell.t
        ops = plan if self._prepared is not None and plan is self._prepared[0] else self.nominal_plan(plan)
        ops = list(ops)
        self.frames.plan(ops)
        self._emit("plan", ops=[writeq(o) for o in ops])
        i = 0
        renames = 0
        while i < len(ops):
            op = ops[i]
            check, step = self.check(op)
            if step is None and check.section == "" and renames < len(ops) and \
                    check.message.endswith("must be a new object name") and self.rename_fresh(ops, i, check.condition):
                renames += 1
                continue
            if step is None:
                if self.replans >= MAX_REPLANS + len(self.failures):
                    self.stopped = f"the plan does not apply at {writeq(op)}: {check.message}"
                    break
                rest = self.replan()
                if rest is None:
                    why = self.dead_end(self.dispatch.state)
                    self.no_recovery = why is not None
                    self.stopped = (f"no plan from the believed state to the goal: no recovery exists: {why}"
                                    if why else "no plan from the believed state to the goal")
                    break
                ops = ops[:i] + rest
                self.frames.plan(ops, done=i)
                self._emit("plan", ops=[writeq(o) for o in ops], replanned_at=i)
                continue
            self._emit("op", index=i + 1, of=len(ops), op=writeq(op), depth=0)
            before = self.dispatch.state
            frame = f"op_{i + 1}"
            done = self.dispatch.run(step, frame)
            if done.event is not None:
                expected = self.domain.apply(before, step)
                recovered = self.recover(done.event, op, done.index, before, expected, 0)
                rec = next((x for x in self.failures if x.task_index == done.index), None)
                if rec is not None:
                    self.frames.note(frame, "failure", Atom(rec.diagnosis))
                if not recovered:
                    break
                self.frames.set_status(frame, "recovered")
                if rec is not None:
                    self.frames.note(frame, "recovery", Atom(rec.recovered_by))
            i += 1
        mates = self.cell.presence().get("mates", {})
        completed = bool(mates) and all(mates.values()) and self.stopped is None
        self.belief_ok = self.belief_ok and self.dispatch.belief_matches()
        wall = time.perf_counter() - t0
        result = SupervisionResult(self.problem, completed, self.dispatch.ops_executed, self.failures,
                                   self.belief_ok, wall, self.dispatch.cell_seconds, self.cell.t - sim0,
                                   self.stopped, self.no_recovery, self.replans, list(self.demon_errors),
                                   self.store_lost)
        self._emit("end", completed=completed)
        return result

    # -- failures ---------------------------------------------------------------------
    def recover(self, event: FailureEvent, op: Any, index: int, before: State, expected: State,
                depth: int, parent: tuple[FailureRecord, Diagnosis] | None = None) -> bool:
        """Diagnose the failure of `op`, recover from it on the cell and learn;
        True when the believed state is the expected one again. `parent` is
        the failure whose recovery this operation belongs to."""
        t0 = time.perf_counter()
        d = self.diagnoser.diagnose(event, op, before)
        rec = FailureRecord(writeq(op), index, op_text(event.elementary), event.expectation, d.text,
                            "unknown_failure" if d.unknown else d.cls, d.confidence, depth)
        classes = failure_taxonomy(self.engine)
        rec.diagnosis_classes = classes.unknown if d.unknown else classes.classes(d.term)
        self._current = (rec, d)
        self.failures.append(rec)
        self._emit("failure", record=rec, diagnosis=d)
        if depth > self.max_depth or len(self.failures) > MAX_FAILURES:
            rec.message = "too many failures in a row: the cell needs a person"
            return self._unrecovered(rec, t0)
        failure = before if d.unknown else d.failure_state
        replaced = RecoveryGoal.replaced_types(failure, self.vocab, expected)
        goal = RecoveryGoal(self.domain, expected, replaced)
        outer_nested, self._nested_types = self._nested_types, set()
        claims = len(self._claimed)
        try:
            ok = self._recover(rec, d, op, before, expected, depth, parent, t0, failure, replaced, goal)
        finally:
            done, self._nested_types = self._nested_types, outer_nested
            self._release_claims(claims)    # after the learning: whoever waits finds the episode
        if ok:
            # what this recovery replaced, and what those nested in it did, the
            # recovery this one is nested in has replaced too
            self._nested_types |= done | replaced
        return ok

    def _recover(self, rec: FailureRecord, d: Diagnosis, op: Any, before: State, expected: State, depth: int,
                 parent: tuple[FailureRecord, Diagnosis] | None, t0: float, failure: State, replaced: set[Any],
                 goal: RecoveryGoal) -> bool:
        self.dispatch.state = failure
        t_plan = time.perf_counter()
        demo: Demonstration | None = None
        steps: list[Any] | None = None
        watch: FamilyWatch | None = None
        moved = None
        if parent is not None and self.remedied_before(rec, parent[0]):
            moved = self.move_suspects(d, failure, op)
            if not moved:
                rec.message = REPEATED + " and its remedy: its cause is not the one diagnosed"
                return self._unrecovered(rec, t0)
            rec.message = REPEATED + " and its remedy: the loose parts that may stand in the way are moved first"
        remedy = self.remedy(rec, d, parent, failure, op) if parent is not None and not moved else None
        if remedy:
            # what the remedy takes away is not expected back
            gone = [f for f in remedy[1] if f in expected.facts]
            expected = expected.apply(gone, [])
            goal = RecoveryGoal(self.domain, expected, replaced)
            remedy = remedy[0]
        if moved:
            steps, rec.recovered_by = moved + [op], "planner"
        elif goal.reached(failure):
            steps, rec.recovered_by = [], "planner"
        elif remedy:
            steps, rec.recovered_by = remedy, "planner"
        elif not d.unknown and self.store is not None:
            watch = self._watch(op, d)       # before retrieving: what another cell stores from now on shows
            try:
                steps = self._from_episode(rec, op, d, failure, expected, replaced)
                if steps is None and not self.no_recovery and watch is not None and watch.arrived() is not None:
                    # another supervisor on this store learned the family while
                    # this one looked (a fleet): retrieved before anyone is asked
                    steps = self._from_elsewhere(rec, op, d, failure, expected, replaced)
            except StoreError as e:
                return self._store_lost(rec, e, t0)
            if steps is None and self.no_recovery:
                return self._unrecovered(rec, t0)
        if steps is None and watch is not None and not isinstance(self.demonstrator, NoDemonstrator):
            try:
                steps = self._claim_or_wait(rec, op, d, watch, depth, failure, expected, replaced)
            except StoreError as e:
                return self._store_lost(rec, e, t0)
            if steps is None and self.no_recovery:
                return self._unrecovered(rec, t0)
        if steps is None:
            request = self._request(op, d, failure, expected, replaced, depth, goal)
            elsewhere: list[list[Any]] = []
            if watch is not None:
                self._offer_arrivals(request, watch, elsewhere, rec, op, d, failure, expected, replaced)
            demo = self.demonstrator.demonstrate(request)
            if demo is None and not elsewhere and request.use_arrived is not None and request.arrived is not None \
                    and request.arrived(0.0) is not None:
                request.use_arrived()      # after a demonstrator that does not look while it works
            for warning in request.warnings:
                rec.warnings.append(warning)
                self._emit("warning", record=rec, message=warning)
            if demo is None and elsewhere:
                steps = elsewhere[0]
            elif demo is None and self.no_recovery and not request.executed:
                return self._unrecovered(rec, t0)        # the episode that came proved it
            elif demo is None and request.no_recovery is not None:
                rec.message = f"no recovery exists: {request.no_recovery}"
                self.no_recovery = True
                return self._unrecovered(rec, t0)
            elif demo is None:
                rec.message = "; ".join(request.notes) or (
                    "no episode fits and no operator to ask" if isinstance(self.demonstrator, NoDemonstrator)
                    else "the operator gave no recovery")
                return self._unrecovered(rec, t0)
            else:
                rec.recovered_by, rec.demonstrated = demo.by, True
                steps = [parse_op(s, self.engine) if isinstance(s, str) else s for s in demo.steps]
        rec.planning_seconds = time.perf_counter() - t_plan
        if demo is not None and demo.executed:
            ok = self.widened(goal, expected).reached(self.dispatch.state)
            executed = steps
        else:
            ok, executed = self.execute_recovery(steps, op, d, expected, goal, depth)
        self._record_uses(rec, ok and rec.recovered_by == "episode")
        rec.recovery_plan = [writeq(s) for s in executed]
        rec.recovery_seconds = time.perf_counter() - t0
        if not ok:
            rec.message = rec.message or "the recovery did not bring the cell to the state the plan expected"
            return self._unrecovered(rec, t0)
        rec.belief_matches_sensors = self.dispatch.belief_matches()
        self.belief_ok &= rec.belief_matches_sensors
        # a recovery found without an episode is learned, whoever found it: a
        # demonstration, the planner as expert, or the complete search (its
        # episode then serves the family next time); learned_episode says which
        if not d.unknown and steps and not rec.given_up and not moved and (demo is not None or rec.recovered_by in ("planner", "search")):
            self._learn(rec, op, d, before, failure, expected, steps,
                        demo.source or demo.by if demo else rec.recovered_by)
        rec.recovery_seconds = time.perf_counter() - t0
        self._emit("recovered", record=rec)
        return True

    def move_suspects(self, d: Diagnosis, failure: State, op: Any) -> list[Any] | None:
        """The steps that take up and put down again, at a free table spot,
        the first loose part not moved before that may stand in the way of
        `op` (obstruction_suspect/5, maintenance.kb); None when there is none,
        or no plan moves it. The goals name a few facts only: breadth first
        (the kb's estimate is for whole states)."""
        obj, take, leave = Var(), Var(), Var()
        with self.engine.overlay(failure) as e:
            suspects = {resolve(Struct("s", (obj, take, leave))).args
                        for _ in e.run(Struct("obstruction_suspect", (d.term, op, obj, take, leave)))}
        for o, take_goal, leave_goal in sorted(suspects, key=lambda s: writeq(s[0])):
            if o in self._moved:
                continue
            self._moved.add(o)
            steps, state = [], failure
            for goal in (take_goal, leave_goal):
                found = plan_search(self.domain, state, goal, "bfs", max_expansions=min(self.budget, SUSPECT_NODES))
                if not found.steps:
                    break
                steps += [s.op for s in found.steps]
                for s in found.steps:
                    state = self.domain.apply(state, s)
            else:
                return steps
        return None

    @staticmethod
    def remedied_before(rec: FailureRecord, prec: FailureRecord) -> bool:
        """The failure is the one whose remedy was the recovery just run: a
        second remedy would meet the same cause."""
        return prec.op == rec.op and prec.diagnosis_class == rec.diagnosis_class and \
            prec.message.startswith(REPEATED + ":")

    def remedy(self, rec: FailureRecord, d: Diagnosis, parent: tuple[FailureRecord, Diagnosis], failure: State,
               op: Any) -> tuple[list[Any], list[Any]] | None:
        """When the operation a recovery did again fails again the same way,
        repeated_failure_remedy/2 (maintenance.kb) of both diagnoses, then the
        operation once more -- the steps that apply, in order -- and the facts
        the remedy deletes."""
        prec, pd = parent
        if prec.op != rec.op or prec.diagnosis_class != rec.diagnosis_class or d.unknown:
            return None
        steps: list[Any] = []
        for term in (pd.term, d.term):
            v = Var()
            for _ in self.engine.run(Struct("repeated_failure_remedy", (term, v))):
                steps += [resolve(s) for s in to_list(resolve(v)) or []]
                break
        state, out, deleted = failure, [], []
        for s in steps:
            check, step = self.domain.check_step(state, s)
            if check.ok and step is not None and s not in out:
                out.append(s)
                deleted += step.delete
                state = self.domain.apply(state, step)
        if not out:
            return None
        rec.message = REPEATED + ": its cause has stayed"
        return out + [op], deleted

    def _unrecovered(self, rec: FailureRecord, t0: float) -> bool:
        self._record_uses(rec, False)
        rec.recovered_by = "none"
        rec.recovery_seconds = time.perf_counter() - t0
        self.stopped = self.stopped or f"unrecovered failure of {rec.op}: {rec.message}"
        self._emit("unrecovered", record=rec)
        return False

    def _store_lost(self, rec: FailureRecord, e: StoreError, t0: float) -> bool:
        """The store could not be read for the retrieval (a server away past
        RECALL_STORE_TIMEOUT, a file locked as long): the run stops here,
        `store_lost` saying why (`recall supervise` exit 8; a fleet's
        product stopped, not crashed)."""
        rec.message = f"the episode store was lost during the retrieval: {e}"
        self.store_lost = str(e)
        self.stopped = self.stopped or rec.message
        return self._unrecovered(rec, t0)

    def _watch(self, op: Any, d: Diagnosis) -> FamilyWatch | None:
        """A watch of the failure's family on the store (kb.episodes.store_watch),
        None when the store cannot be read now."""
        try:
            return FamilyWatch(self.store, op, d.term)
        except StoreError:
            return None

    def _claim_or_wait(self, rec: FailureRecord, op: Any, d: Diagnosis, watch: FamilyWatch, depth: int,
                       failure: State, expected: State, replaced: set[Any]) -> list[Any] | None:
        """Claim the demonstration of the failure's family (kb.episodes.store_claims);
        when another supervisor on the store holds the claim -- it is being
        demonstrated there now -- wait up to `claim_wait` seconds for its
        episode and take the recovery it leads to. None: this supervisor asks
        (holding the claim, unless the wait ran out). A recovery's own failure
        (depth > 0) never waits: a supervisor that waits then holds no claim,
        so no two wait for each other."""
        if self._claim(op, d) or depth > 0 or self.claim_wait <= 0:
            return None
        self._emit("waiting", record=rec, seconds=self.claim_wait)
        t0 = time.monotonic()
        deadline = t0 + self.claim_wait
        try:
            while time.monotonic() < deadline:
                if watch.arrived(min(1.0, max(0.0, deadline - time.monotonic()))) is not None:
                    steps = self._from_elsewhere(rec, op, d, failure, expected, replaced)
                    if steps is not None or self.no_recovery:
                        return steps
                if self._claim(op, d):       # the claimant is done, or gone
                    if watch.arrived(0.0) is not None:
                        return self._from_elsewhere(rec, op, d, failure, expected, replaced)
                    return None
            warning = (f"waited {self.claim_wait:g} s for another supervisor's demonstration of this failure's "
                       f"family (RECALL_CLAIM_WAIT); asking here")
            rec.warnings.append(warning)
            self._emit("warning", record=rec, message=warning)
            return None
        finally:
            rec.waited_seconds = time.monotonic() - t0

    def _claim(self, op: Any, d: Diagnosis) -> bool:
        """Claim the failure's family on the store; True when this supervisor holds it."""
        if not self.store.claim(op, d.term):
            return False
        self._claimed.append((op, d.term))
        return True

    def _release_claims(self, keep: int) -> None:
        while len(self._claimed) > keep:
            self.store.release(*self._claimed.pop())

    def _from_elsewhere(self, rec: FailureRecord, op: Any, d: Diagnosis, failure: State, expected: State,
                        replaced: set[Any]) -> list[Any] | None:
        """The retrieval again, once another cell stored an episode of the
        family (`_from_episode`); the episodes tried by both are recorded."""
        tried = rec.tried
        steps = self._from_episode(rec, op, d, failure, expected, replaced)
        rec.tried = tried + [t for t in rec.tried if t not in tried]
        if steps is not None:
            rec.learned_elsewhere = True
            self._emit("learned_elsewhere", record=rec)
        return steps

    def _offer_arrivals(self, request: DemonstrationRequest, watch: FamilyWatch, elsewhere: list[list[Any]],
                        rec: FailureRecord, op: Any, d: Diagnosis, failure: State, expected: State,
                        replaced: set[Any]) -> None:
        """Give the request `arrived` and `use_arrived` (kb.supervision.demonstrators):
        an episode another cell stores meanwhile, its recovery put in `elsewhere`."""
        def arrived(timeout: float = 0.0) -> int | None:
            # once a step was dispatched the cell has left the failure state
            return None if request.executed else watch.arrived(timeout)

        def use_arrived() -> bool:
            if request.executed or elsewhere:
                return bool(elsewhere)
            try:
                steps = self._from_elsewhere(rec, op, d, failure, expected, replaced)
            except StoreError as e:      # the demonstration goes on; retrieval said why
                rec.warnings.append(f"another cell's episode could not be read: {e}")
                return False
            if steps is not None:
                elsewhere.append(steps)
            return steps is not None or self.no_recovery

        request.arrived, request.use_arrived = arrived, use_arrived

    def _from_episode(self, rec: FailureRecord, op: Any, d: Diagnosis, failure: State, expected: State,
                      replaced: set[Any]) -> list[Any] | None:
        """The recovery a stored episode of (op, diagnosis) leads to; when
        episodes match but no skeleton fits, the complete search's (recovered_by
        "search", learned afterwards as an episode of its own); None when no episode matches or
        no plan is found (then the operator is asked)."""
        r = plan_recovery(self.domain, failure, op, d.term, expected, self.store, budget=self.budget,
                          replaced_types=replaced, search_unmatched=False, order=self.order,
                          heuristic=self.heuristic)
        for warning in r.warnings:
            rec.warnings.append(warning)
            self._emit("warning", record=rec, message=warning)
        rec.tried = r.tried
        if r.matched == 0:
            return None
        if r.unsolvable:
            rec.message = f"no recovery exists: {r.reason}"
            self.no_recovery = True
            return None
        if not r.solved:
            return None
        if r.solved_by == "skeleton":
            rec.episode, rec.recovered_by, rec.retrieved_by = r.episode, "episode", r.retrieved_by
        else:
            rec.recovered_by = "search"
        return [s.op for s in r.steps]

    def execute_recovery(self, steps: list[Any], failed_op: Any, d: Diagnosis, expected: State,
                         goal: RecoveryGoal, depth: int) -> tuple[bool, list[Any]]:
        """Run a recovery plan on the cell, monitored; a step that no longer
        applies after a nested failure gets the rest replanned."""
        failure_rec = self._current[0]
        plan = self.runs_first(list(steps), goal)
        executed: list[Any] = []
        replans = 0
        gave_up = False          # an object given up (once per recovery)
        i = 0
        while True:
            while i < len(plan):
                op = plan[i]
                check, step = self.domain.check_step(self.dispatch.state, op)
                if not check.ok or step is None:
                    break
                self._emit("op", index=i + 1, of=len(plan), op=writeq(op), depth=depth + 1)
                before = self.dispatch.state
                done = self.dispatch.run(step)
                executed.append(op)
                if done.event is not None:
                    stopped = self.stopped
                    if not self.recover(done.event, op, done.index, before, self.domain.apply(before, step),
                                        depth + 1, (failure_rec, d)):
                        given_up = None if self.no_recovery or self.store_lost or gave_up else self.give_up(op, goal, expected, failure_rec)
                        if given_up is None:
                            return False, executed
                        goal, gave_up, self.stopped = given_up, True, stopped
                        break
                    goal = self.widened(goal, expected)
                i += 1
            if goal.reached(self.dispatch.state):
                return True, executed
            if replans >= MAX_REPLANS:
                return False, executed
            replans += 1
            r = plan_recovery(self.domain, self.dispatch.state, failed_op, d.term, expected, guided=False,
                              budget=self.budget, replaced_types=goal.types, heuristic=self.heuristic)
            if not r.solved:
                if r.unsolvable:
                    failure_rec.message = f"no recovery exists: {r.reason}"
                    self.no_recovery = True
                return False, executed
            plan, i = [s.op for s in r.steps], 0

    def give_up(self, op: Any, goal: RecoveryGoal, expected: State, rec: FailureRecord) -> RecoveryGoal | None:
        """When the recovery of `op` failed, the object it takes given up
        (given_up_when_unrecovered/2, maintenance.kb): its fact joins the
        belief and the goal takes a part of its type from the stock; None
        when the kb gives nothing up for `op`."""
        v = Var()
        for _ in self.engine.run(Struct("given_up_when_unrecovered", (op, v))):
            fact = resolve(v)
            break
        else:
            return None
        obj = fact.args[0] if type(fact) is Struct and fact.args else None
        types = {f.args[1] for f in self.dispatch.state.facts
                 if type(f) is Struct and f.name == self.vocab.typed and f.args[0] == obj}
        if not types:
            return None
        self.dispatch.state = self.dispatch.state.apply([], [fact])
        self._nested_types |= types
        message = (f"{writeq(obj)} given up: its recovery failed, so it is believed {writeq(fact)} "
                   f"and another {', '.join(writeq(t) for t in types)} stands for it")
        rec.warnings.append(message)
        rec.given_up.append(writeq(fact))
        self._emit("warning", record=rec, message=message)
        return RecoveryGoal(self.domain, expected, goal.types | types)

    def widened(self, goal: RecoveryGoal, expected: State) -> RecoveryGoal:
        """`goal` once the recoveries nested in the running one have replaced
        parts: the stock of those types may have given the replacements."""
        if self._nested_types <= goal.types:
            return goal
        return RecoveryGoal(self.domain, expected, goal.types | self._nested_types)

    def runs_first(self, steps: list[Any], goal: RecoveryGoal) -> list[Any]:
        """The plan with its steps of the classes that run first
        (recovery_runs_first/1: a repair before the robot moves again) moved to
        the front, when the plan so ordered still applies step by step from the
        believed state and reaches the goal; else the plan as it is."""
        classes = operator_classes(self.domain)
        first = [s for s in steps if classes.get(s.name if type(s) is Struct else "") in self.first_classes]
        if not first or steps[:len(first)] == first:
            return steps
        ordered = first + [s for s in steps if classes.get(s.name if type(s) is Struct else "")
                           not in self.first_classes]
        run = self.domain.replay(self.dispatch.state, ordered)
        return ordered if run.ok and goal.reached(run.state) else steps

    def _request(self, op: Any, d: Diagnosis, failure: State, expected: State, replaced: set[Any], depth: int,
                 goal: RecoveryGoal) -> DemonstrationRequest:
        parent = self._current
        def try_step(text: str) -> StepOutcome:
            try:
                term = parse_op(text, self.engine)
            except RecallError as e:
                return StepOutcome(False, str(e))
            check, step = self.domain.check_step(self.dispatch.state, term)
            if not check.ok or step is None:
                return StepOutcome(False, check.message)
            before = self.dispatch.state
            done = self.dispatch.run(step)
            req.executed.append(term)
            if done.event is None:
                return StepOutcome(True, "done", moved=True)
            ok = self.recover(done.event, term, done.index, before, self.domain.apply(before, step), depth + 1,
                              parent)
            last = self.failures[-1]
            return StepOutcome(ok, f"it failed ({last.diagnosis}) and was "
                                   + ("recovered" if ok else "not recovered"), moved=True)

        def goal_reached() -> tuple[bool, str]:
            if goal.reached(self.dispatch.state):
                return True, "the cell is where the plan expected it"
            missing = [f for f in expected.sorted_facts() if f not in self.dispatch.state.facts]
            return False, "still to reach: " + ", ".join(writeq(f) for f in missing[:6]) + \
                (" ..." if len(missing) > 6 else "")

        req = DemonstrationRequest(self.domain, op, d, failure, expected, replaced, depth, try_step, goal_reached,
                                   self.cell.snapshot, lambda: self.dispatch.state)
        return req

    def _learn(self, rec: FailureRecord, op: Any, d: Diagnosis, before: State, failure: State, expected: State,
               steps: list[Any], source: str) -> None:
        if self.store is None:
            return
        situation = situation_of(self.problem, op, d.term, before, failure, expected, steps, d.delete, d.add,
                                 source)
        try:
            episode, eid = learn_recovery(self.domain, self.store, situation)
        except StoreError as e:         # learned but not kept: the caller says so and exits non-zero
            rec.message = f"not learned: {e}"
            rec.store_error = str(e)
            return
        except RecallError as e:
            rec.message = f"not learned: {e}"
            return
        rec.learned_episode = eid
        self._emit("learned", record=rec, episode=episode, id=eid)

    def _record_uses(self, rec: FailureRecord, ok: bool) -> None:
        """The record of the episodes tried for this failure: each retrieved
        once, the one whose plan the cell completed worked (EpisodeStore.record_uses)."""
        record = getattr(self.store, "record_uses", None)
        tried, rec.tried = rec.tried, []          # recorded once
        if not tried or record is None:
            return
        try:
            retired = record(tried, rec.episode if ok else None)
        except StoreError as e:
            rec.warnings.append(f"the episodes' record was not updated: {e}")
            return
        for eid in retired:
            message = f"episode {eid} retired: its plans failed {RETIRE_AFTER} times in a row"
            rec.warnings.append(message)
            self._emit("warning", record=rec, message=message)

    def _demon_error(self, message: str) -> None:
        self.demon_errors.append(message)
        self._emit("demon_error", message=message)

    def _emit(self, event: str, **info: Any) -> None:
        if self.progress is not None:
            self.progress({"event": event, **info})


def relevant_facts(engine: Engine, state: State, op: Any, diagnosis: Any) -> list[str]:
    """The believed facts about what the failure concerns -- the entities the
    diagnosis names, the objects the failed operation handles, and the
    resource that runs it (its first argument) -- what an operator looks at first."""
    typed = fluent_for(engine, "type")
    objects = {f.args[0] for f in state.facts if type(f) is Struct and f.name == typed}
    names: set[Any] = set()
    d = deref(diagnosis)
    if type(d) is Struct:
        names |= {a for a in d.args if type(deref(a)) is Atom}
    o = deref(op)
    if type(o) is Struct:
        names |= {a for a in o.args if a in objects}
        names.add(o.args[0])
    return [writeq(f) for f in state.sorted_facts() if type(f) is Struct and any(a in names for a in f.args)]


def rename(t: Any, old: Atom, new: Atom) -> Any:
    """`t` with the atom `old` replaced by `new` everywhere."""
    t = deref(t)
    if t == old:
        return new
    if type(t) is Struct:
        return Struct(t.name, tuple(rename(a, old, new) for a in t.args))
    return t
