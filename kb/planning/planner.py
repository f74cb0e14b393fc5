"""The nominal planner: best-first (A*) forward search over task-level operators.

Everything domain-specific comes from the kb through the engine:
  * operators -- tasklevel_operator frames (kb/operators.py compiles their
    preconditions into one clause each);
  * applicability -- proved against the state as the engine's fluent overlay
    (`fluent/1` declarations say which predicates are state);
  * the estimate -- `cost_estimate(State, Goal, Cost)` rules (planning.kb);
  * equivalence -- `interchangeable/1` types: objects with the same
    description are renamed to it in a canonical signature, computed once per
    state (kb/state.py); duplicates are detected by signature.

Search (A*): f = g + h with h from cost_estimate/3; ties go to the deeper node
(larger g), then to the older one. A state whose estimate fails is a dead end.
With an admissible estimate (planning.kb states the argument for the shipped
one) the first goal state popped is optimal; nodes are reopened when a
cheaper path to a known signature turns up, so consistency is not needed.
The paper's original strategy, depth-first with the best-scored successor
first, is `strategy="dfs"`.
`heuristic` ("kb" by default; "ff", "add", "blind") swaps the kb's estimate
for one computed from the ground task alone (kb.planning.heuristics): A*
with ff or add is not proved optimal, with blind it is (uniform cost).

The reusable pieces (issue 4 builds on them): `Domain.applicable`,
`Domain.apply`, `Domain.successors`, `Domain.goal_holds`, `Domain.estimate`,
`Domain.signature`, `Domain.check_step` and `validate`.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recall.kb.load import DATA_FACTS, load_engine
from recall.kb.operators import OP_PRED, Operator, compile_operators, facts_of, fluent_keys, load_operators, translate
from recall.kb.planning import reachability
from recall.kb.planning.estimates import AssemblyEstimate, Target, fluent_roles
from recall.kb.planning.grounding import (
    Grounder,
    Undeferrable,
    changed_fluents,
    constants_of,
    deferred_constants,
    fact_key,
)
from recall.kb.planning.heuristics import ADMISSIBLE, HEURISTICS, relaxed_estimate
from recall.kb.planning.search import SearchResult, best_first
from recall.kb.planning.search import depth_first as dfs_search
from recall.kb.planning.task import FRESH_PREFIX, GroundingError, GroundOp, GroundTask, next_fresh, ones
from recall.kb.planning.task_cache import family_key, load_task, specialize, store_task, task_key
from recall.kb.state import Canonicalizer, State
from recall.lang import Engine, RecallError, read_term, writeq
from recall.lang.terms import (
    NIL,
    Atom,
    Struct,
    Var,
    deref,
    functor_key,
    mklist,
    resolve,
    substitute,
    to_list,
    variables_of,
)


class PlanningError(RecallError):
    """A problem the planner cannot work on (unknown problem, bad kb)."""


# ---------------------------------------------------------------------------
# terms


def is_ground(t: Any) -> bool:
    return not variables_of(t)


def parse_op(text: str, engine: Engine | None = None) -> Any:
    kw = {"ops": engine.ops, "flags": engine.flags} if engine is not None else {}
    t, _ = read_term(text, **kw)
    return t


# ---------------------------------------------------------------------------
@dataclass
class Step:
    op: Any            # ground operation term
    operator: Operator
    delete: list[Any]
    add: list[Any]

    def text(self) -> str:
        return writeq(self.op)


@dataclass
class Replay:
    """A plan run on the believed state by Domain.replay."""

    states: list[State]            # states[0] the start; states[i + 1] after steps[i]
    steps: list[Step]              # the steps that applied
    failed_at: int | None = None   # 0-based index of the first op that does not apply
    failed_op: Any = None          # that op, as a term
    check: StepCheck | None = None  # why it does not apply

    @property
    def ok(self) -> bool:
        return self.failed_at is None

    @property
    def state(self) -> State:
        """The state after the last step that applied."""
        return self.states[-1]


@dataclass
class StepCheck:
    ok: bool
    condition: Any = None       # the first unmet condition (with the step's bindings)
    section: str = ""           # Info, Keep, Del or "" (unknown operator, freshness)
    message: str = ""


class Domain:
    """The planning domain of an engine loaded with the kb."""

    def __init__(self, engine: Engine) -> None:
        self.engine = engine
        self.fluents = fluent_keys(engine)
        self.fluents_by_name = {name for name, _ in self.fluents}
        if not self.fluents:
            raise PlanningError("the kb declares no fluents (fluent/1)")
        from recall.lang.dispatch import K_FLUENT
        stale = [k for k in self.fluents if k in engine.table and engine.table[k][0] != K_FLUENT]
        for name, arity in self.fluents:
            engine.declare_fluent(name, arity)
        if stale:
            # Rules were compiled before the fluents were declared (an engine
            # without declare_fluent/1): their calls are bound to the database,
            # so load the files again.
            for source, keys in list(engine.loaded_files.items()):
                if set(keys) <= DATA_FACTS:
                    continue        # facts only (a situation, model or envelope file is data: never consulted)
                if not source.startswith("<") and Path(source).exists():
                    engine.consult_file(source)
        self.operators = load_operators(engine)
        if not self.operators:
            raise PlanningError("the kb defines no task-level operators")
        self.by_name = {op.name: op for op in self.operators}
        self.by_key = {op.key: op for op in self.operators}
        compile_operators(engine, self.operators)
        types = {writeq(t) for (t,) in facts_of(engine, "interchangeable", None)}
        positions = {k: tuple(i for i, t in enumerate(ts) if t in types)
                     for k, ts in self.fluents.items()}
        self.canon = Canonicalizer({k: v for k, v in positions.items() if v})
        self.has_estimate = ("cost_estimate", 3) in engine.preds
        self._tasks: dict[Any, GroundTask] = {}
        self._families: dict[tuple, GroundTask] = {}     # (constants, first new, pool) -> a task to specialize
        # the Datalog program of the reachability, consulted once per set of deferred constants (False: not Datalog)
        self._reachability: dict[frozenset, Any] = {}
        # the supervisor's nominal plans from a state, by (state, goal): a replan
        # from a state met before is the same plan
        self.nominal_plans: dict[tuple[frozenset, str], Any] = {}
        self._changed: set | None = None
        self._deferred: frozenset[tuple[str, int]] = frozenset()
        # keep ground tasks on disk (kb.planning.task_cache): only for an engine whose
        # clauses all come from files and are not changed at run time
        self.disk_cache = False
        self.inert: frozenset = frozenset()     # predicates no ground task depends on (kb.planning.task_cache)

    # -- states -----------------------------------------------------------------
    def state(self, facts: Iterable[Any]) -> State:
        out = []
        for f in facts:
            f = resolve(f)
            key = functor_key(f)
            if key not in self.fluents:
                raise PlanningError(f"not a fluent: {writeq(f)} (declare it with fluent/1)")
            if not is_ground(f):
                raise PlanningError(f"state facts must be ground: {writeq(f)}")
            out.append(f)
        return State(out)

    def signature(self, state: State) -> Any:
        return self.canon.signature(state)

    def new_objects(self, goal: Any) -> int:
        """How many new objects a plan toward `goal` (a fact list) may create
        (planning.kb's new_objects_bound/2; none when the kb does not say)."""
        n = Var()
        for _ in self.engine.run(Struct("new_objects_bound", (goal, n))):
            v = deref(n)
            return v if isinstance(v, int) else 0
        return 0

    def task(self, initial: State, goal: Any) -> GroundTask:
        """The ground task from `initial` (kb.planning.grounding), cached per state and pool size."""
        n = self.new_objects(goal)
        key = (initial.facts, n)
        hit = self._tasks.get(key)
        if hit is None:
            hit = self._tasks[key] = self._ground(initial, n)
        return hit

    def _ground(self, initial: State, n: int) -> GroundTask:
        """The task of a family (the same constants, the deferred ones aside,
        and the same pool), specialized to this state (kb.planning.task_cache.specialize);
        grounded once per family, and kept on disk with the exact task when
        the disk cache is on."""
        exact = task_key(self.engine, initial.facts, n, self.inert) if self.disk_cache else None
        if exact is not None:
            hit = load_task(exact, self.by_name)
            if hit is not None:
                return hit
        if self._changed is None:
            self._changed = changed_fluents(self.operators)
            self._deferred = deferred_constants(self.engine) - self._changed
        kept = [f for f in initial.facts if fact_key(f) not in self._deferred]
        constants = constants_of(kept, self._changed)
        first = next_fresh(initial.facts)
        family = family_key(self.engine, constants, first, n, self.inert) if self.disk_cache else None
        memo = (frozenset(constants), first, n)
        base = self._families.get(memo) or (load_task(family, self.by_name) if family is not None else None)
        if base is None:
            try:
                base = self._grounded(kept, n, self._deferred)
            except Undeferrable:          # the kb defers a constant an operator binds on
                base = None
            else:
                if family is not None:
                    store_task(family, base, self.canon.positions)
        if base is not None:
            self._families[memo] = base
        hit = specialize(base, initial.facts, self.canon.positions) if base is not None else None
        if hit is None and base is not None:
            # a fact the family task does not know (an intruder, a fed
            # object of another type): the family is grounded again from what
            # it was grounded from and this state together, so that the next
            # state with such a fact is specialized too
            wider = self._widened(base, kept, n)
            hit = specialize(wider, initial.facts, self.canon.positions) if wider is not None else None
            if hit is not None:
                self._families[memo] = wider
                if family is not None:
                    store_task(family, wider, self.canon.positions)
        if hit is None:
            # a fact the family task does not know (a defect no operation
            # tests, a state outside its closure): this state alone
            hit = self._grounded(initial.facts, n)
        if exact is not None:
            store_task(exact, hit, self.canon.positions)
        return hit

    def _widened(self, base: GroundTask, kept: list[Any], n: int) -> GroundTask | None:
        """The family task grounded from the initial facts of `base` and
        `kept` together (a relaxed closure: every state of either is
        specialized from it as from its own), or None."""
        init = {base.facts[i] for i in ones(base.init & ~base.hidden)}
        try:
            return self._grounded(sorted(init.union(kept), key=writeq), n, self._deferred)
        except (Undeferrable, GroundingError):
            return None

    def _grounded(self, facts: list[Any], n: int, deferred: frozenset[tuple[str, int]] = frozenset()) -> GroundTask:
        """The ground task, its reachable facts and operations computed by the
        engine from the Datalog program of the relaxed reachability
        (kb.planning.reachability); by the Python fixpoint when an operator
        has a condition the program cannot state."""
        program = self._reachability.get(deferred)
        if program is None:
            try:
                program = reachability.Reachability(self._grounder(deferred))
            except reachability.NotDatalog:
                program = False
            self._reachability[deferred] = program
        if program:
            try:
                return program.ground(self._grounder(deferred), facts, n)
            except reachability.NotDatalog:
                pass
        return self._grounder(deferred).ground(facts, n)

    def _grounder(self, deferred: frozenset[tuple[str, int]] = frozenset()) -> Grounder:
        return Grounder(self.engine, self.operators, self.fluents, self.canon.positions, deferred)

    # -- operators --------------------------------------------------------------
    def applicable(self, state: State) -> list[Step]:
        """Every applicable ground operation (fresh objects named), once each."""
        e = self.engine
        name, tmpl, dl, al = Var(), Var(), Var(), Var()
        goal = Struct(OP_PRED, (name, tmpl, dl, al))
        raw = []
        with e.overlay(state):
            for _ in e.run(goal):
                raw.append((deref(name).name, resolve(tmpl), resolve(dl), resolve(al)))
        out: list[Step] = []
        seen: set[Any] = set()
        fresh_n = None
        for opname, t, d, a in raw:
            vs = variables_of(t)
            if vs:
                if fresh_n is None:
                    fresh_n = self.next_fresh(state)
                mapping = {id(v): Atom(f"{FRESH_PREFIX}{fresh_n + i}") for i, v in enumerate(vs)}
                t, d, a = substitute(t, mapping), substitute(d, mapping), substitute(a, mapping)
            if t in seen:
                continue
            seen.add(t)
            out.append(Step(t, self.by_name[opname], to_list(d), to_list(a)))
        # deterministic: the engine sees facts in set order, which varies by run
        out.sort(key=Step.text)
        return out

    @staticmethod
    def next_fresh(state: State) -> int:
        return next_fresh(state.facts)

    def apply(self, state: State, step: Step) -> State:
        return state.apply(step.delete, step.add)

    def successors(self, state: State) -> list[tuple[Step, State]]:
        return [(s, state.apply(s.delete, s.add)) for s in self.applicable(state)]

    # -- goal and estimate --------------------------------------------------------
    def holds(self, state: State, condition: Any) -> bool:
        with self.engine.overlay(state) as e:
            return e.once(translate(condition))

    def goal_holds(self, state: State, goal: Any) -> bool:
        items = to_list(goal) if goal is NIL or (type(goal) is Struct and goal.name == ".") else None
        if items is not None and all(is_ground(g) and functor_key(g) in self.fluents for g in items):
            facts = state.facts
            return all(g in facts for g in items)
        return self.holds(state, goal)

    def estimator(self, task: GroundTask, goal: Any, heuristic: str = "kb") -> Callable[[int], float | None]:
        """The estimate as a function of compact states: the kb's ("kb"), or
        one computed from the task alone (kb.planning.heuristics)."""
        if heuristic != "kb":
            return _relaxed(heuristic, self, task, goal)
        if not self.has_estimate:
            return lambda bits: 0
        if ("compiled_estimate", 1) in self.engine.preds:
            target = Target.from_facts(to_list(goal) or [], exact=False, roles=fluent_roles(self.engine))
            if target is not None:
                return AssemblyEstimate(self.engine, task, target)
        return lambda bits: self.estimate(task.state(bits), goal)

    def estimate(self, state: State, goal: Any) -> float | None:
        """cost_estimate/3 for the state, None for a dead end (the rule fails)."""
        if not self.has_estimate:
            return 0
        c = Var()
        with self.engine.overlay(state) as e:
            for _ in e.run(Struct("cost_estimate", (Atom("current"), goal, c))):
                return deref(c)
            return None

    # -- checking a given operation ---------------------------------------------
    def replay(self, state: State, ops: Iterable[Any]) -> Replay:
        """Check and apply `ops` in turn from `state`, up to the first that does
        not apply: the one way a given plan is run on the believed state."""
        states, steps = [state], []
        for i, op in enumerate(ops):
            term = parse_op(op, self.engine) if isinstance(op, str) else op
            check, step = self.check_step(state, term)
            if not check.ok or step is None:
                return Replay(states, steps, i, term, check)
            state = self.apply(state, step)
            states.append(state)
            steps.append(step)
        return Replay(states, steps)

    def check_step(self, state: State, op: Any) -> tuple[StepCheck, Step | None]:
        """Is the ground operation `op` applicable in `state`? The unmet
        condition is the first, in Info, Keep, Del order, whose proof fails
        after the ones before it."""
        op = deref(op)
        operator = self.by_key.get(functor_key(op))
        if operator is None:
            name, arity = functor_key(op)
            return StepCheck(False, op, "", f"no operator {name or writeq(op)}/{arity}"), None
        term = operator.functionality()
        parts = to_list(term)
        e = self.engine
        cond_vars = {id(w) for c in to_list(parts[1]) + to_list(parts[2]) + to_list(parts[3])
                     for w in variables_of(c)}
        fresh = [v for v in variables_of(parts[0]) if id(v) not in cond_vars]
        mark = len(e.trail)
        if not e.unify(parts[0], op):
            e.undo_to(mark)
            return StepCheck(False, op, "", "does not match the operator template"), None
        try:
            seq = [("Info", c) for c in to_list(parts[1])] + [("Keep", c) for c in to_list(parts[2])] \
                + [("Del", c) for c in to_list(parts[3])]
            with e.overlay(state):
                # one proof gives the bindings for Del/Add; only a failed one is
                # taken apart to find the unmet condition
                result = None
                for _ in e.run(translate(mklist([c for _, c in seq]))):
                    result = (resolve(parts[3]), resolve(parts[4]))
                    break
                if result is None:
                    for i in range(len(seq)):
                        if not e.once(translate(mklist([c for _, c in seq[: i + 1]]))):
                            sec, cond = seq[i]
                            # show the condition with the bindings of the conditions before it
                            shown = cond
                            for _ in e.run(translate(mklist([c for _, c in seq[:i]]))):
                                shown = resolve(cond)
                                break
                            return StepCheck(False, shown, sec, f"{sec} condition not satisfied: {writeq(shown)}"), None
                    return StepCheck(False, op, "", "preconditions not satisfied"), None
            for v in fresh:
                name = resolve(v)
                if any(name in f.args for f in state.facts if type(f) is Struct):
                    return StepCheck(False, name, "", f"{writeq(name)} must be a new object name"), None
            d, a = result
            if not (is_ground(d) and is_ground(a)):
                return StepCheck(False, op, "", "the operation leaves effects unbound"), None
            return StepCheck(True), Step(op, operator, to_list(d), to_list(a))
        finally:
            e.undo_to(mark)




# ---------------------------------------------------------------------------
# search
@dataclass
class PlanResult:
    problem: str | None
    plan: list[str]
    steps: list[Step]
    cost: float | None
    expanded: int
    generated: int
    seconds: float
    optimal: bool
    strategy: str = "astar"
    initial_estimate: float | None = None
    solved: bool = True
    heuristic: str = "kb"

    @property
    def length(self) -> int:
        return len(self.plan)

    def to_json(self) -> dict[str, Any]:
        return {"problem": self.problem, "plan": self.plan, "length": self.length, "cost": self.cost,
                "optimal": self.optimal, "expanded": self.expanded, "generated": self.generated,
                "seconds": round(self.seconds, 4), "heuristic": self.heuristic}


Progress = Callable[[dict[str, Any]], None]


def goal_test(domain: Domain, task: GroundTask, goal: Any) -> Callable[[int], bool]:
    """The goal as a test on compact states: a mask when it is a list of
    ground fluents, the engine's proof otherwise."""
    items = to_list(goal) if goal is NIL or (type(goal) is Struct and goal.name == ".") else None
    if items is not None and all(is_ground(g) and functor_key(g) in domain.fluents for g in items):
        mask = 0
        for g in items:
            bit = task.fact_bit(resolve(g))
            if not bit:
                return lambda bits: False           # a goal fact no state can reach
            mask |= bit
        return lambda bits: bits & mask == mask
    return lambda bits: domain.holds(task.state(bits), goal)


def goal_facts(domain: Domain, task: GroundTask, goal: Any) -> list[int] | None:
    """The fact ids of a goal that is a list of ground fluents (an id -1 for
    a fact no state can reach); None for another goal."""
    items = to_list(goal) if goal is NIL or (type(goal) is Struct and goal.name == ".") else None
    if items is None or not all(is_ground(g) and functor_key(g) in domain.fluents for g in items):
        return None
    return [task.index.get(resolve(g), -1) for g in items]


def _relaxed(heuristic: str, domain: Domain, task: GroundTask, goal: Any) -> Callable[[int], float | None]:
    """A task-only estimate toward the goal's facts. A goal that is not a
    fact list gives the relaxation nothing to aim at: 0 everywhere (blind);
    a goal fact outside the task makes every state a dead end."""
    if heuristic not in HEURISTICS:
        raise PlanningError(f"unknown heuristic {heuristic!r} ({', '.join(HEURISTICS)})")
    ids = goal_facts(domain, task, goal)
    if ids is not None and -1 in ids:
        return lambda bits: None
    return relaxed_estimate(heuristic, task, ids or ())


def step_of(op: GroundOp) -> Step:
    return Step(op.op, op.operator, op.delete_facts, op.add_facts)


def _plan_result(problem: str | None, task: GroundTask, r: SearchResult, strategy: str, optimal: bool,
                 heuristic: str = "kb") -> PlanResult:
    steps = [step_of(task.ops[k]) for k in r.path]
    return PlanResult(problem, [s.text() for s in steps], steps, r.cost if r.solved else None, r.expanded,
                      r.generated, r.seconds, optimal and r.solved, strategy, r.initial_estimate, r.solved, heuristic)


def astar(domain: Domain, initial: State, goal: Any, *, problem: str | None = None,
          progress: Progress | None = None, progress_every: int = 200,
          max_expansions: int | None = None, use_estimate: bool = True, lazy: bool = True,
          heuristic: str = "kb") -> PlanResult:
    """A* on f = g + h over the ground task (kb.planning.search.best_first), h from
    cost_estimate/3 (kb.planning.estimates) or a task-only `heuristic`
    (kb.planning.heuristics); optimal when the estimate is admissible: the
    kb's, or blind -- never ff or add."""
    t0 = time.perf_counter()
    task = domain.task(initial, goal)
    if not use_estimate:
        heuristic = "blind"
    estimate = domain.estimator(task, goal, heuristic)
    r = best_first(task, task.bits(initial), goal_test(domain, task, goal), estimate,
                   max_expansions=max_expansions, progress=progress, progress_every=progress_every, lazy=lazy)
    r.seconds = time.perf_counter() - t0
    optimal = domain.has_estimate if heuristic == "kb" else heuristic in ADMISSIBLE
    return _plan_result(problem, task, r, "astar", optimal, heuristic)


def depth_first(domain: Domain, initial: State, goal: Any, *, problem: str | None = None,
                progress: Progress | None = None, progress_every: int = 200,
                max_expansions: int | None = None, heuristic: str = "kb") -> PlanResult:
    """The paper's strategy: depth-first, the successor with the best estimate
    first; backtracks from dead ends; never revisits a signature."""
    t0 = time.perf_counter()
    task = domain.task(initial, goal)
    r = dfs_search(task, task.bits(initial), goal_test(domain, task, goal), domain.estimator(task, goal, heuristic),
                   max_expansions=max_expansions, progress=progress, progress_every=progress_every)
    r.seconds = time.perf_counter() - t0
    return _plan_result(problem, task, r, "dfs", False, heuristic)


def plan_search(domain: Domain, initial: State, goal: Any, strategy: str = "astar", **kw: Any) -> PlanResult:
    if strategy == "astar":
        return astar(domain, initial, goal, **kw)
    if strategy == "dfs":
        return depth_first(domain, initial, goal, **kw)
    if strategy == "bfs":
        if kw.pop("heuristic", "blind") not in ("kb", "blind"):
            raise PlanningError("strategy bfs uses no estimate: a heuristic applies to astar and dfs")
        return astar(domain, initial, goal, use_estimate=False, **kw)
    raise PlanningError(f"unknown strategy {strategy!r} (astar, dfs, bfs)")


# ---------------------------------------------------------------------------
# problems
def problem_names(engine: Engine) -> list[str]:
    if ("problem", 2) not in engine.preds:
        return []
    return sorted({problem_name(p) for p, _ in facts_of(engine, "problem", None, None)})


def known_problems(names: Sequence[str]) -> str:
    """The names for a message, each written as the kb writes it ('my plug')."""
    return ", ".join(writeq(Atom(n)) for n in names) or "none"


def problem_name(term: Any) -> str:
    """A problem's name as the command line gives it: an atom's own text,
    unquoted (`--problem 'my plug'` is the atom 'my plug', as the cell
    layout names its products); any other term written as it reads."""
    term = deref(term)
    return term.name if type(term) is Atom else writeq(term)


def problem_of(engine: Engine, domain: Domain, name: str) -> tuple[State, Any]:
    names = problem_names(engine)
    if name not in names:
        raise PlanningError(f"unknown problem {name!r} (known: {known_problems(names)})")
    p = Atom(name)
    s, g = Var(), Var()
    init = goal = None
    for _ in engine.run(Struct("initial_state", (p, s))):
        init = resolve(s)
        break
    for _ in engine.run(Struct("goal_state", (p, g))):
        goal = resolve(g)
        break
    if init is None or goal is None:
        raise PlanningError(f"problem {name}: no initial_state/2 or goal_state/2 for it")
    return domain.state(to_list(init)), goal


# ---------------------------------------------------------------------------
# validation
@dataclass
class Validation:
    ok: bool
    steps: int                      # steps that applied
    failed_step: int | None = None  # 1-based index of the failing step
    op: str | None = None
    condition: str | None = None
    section: str = ""
    message: str = ""
    final_state: State | None = None
    goal_met: bool = False

    def __bool__(self) -> bool:
        return self.ok


def validate(engine_or_domain: Engine | Domain, problem_or_initial_state: Any, plan: Sequence[Any],
             goal: Any = None) -> Validation:
    """Replay `plan` (op strings or terms): every step's preconditions must hold
    in the state it is applied to, and the goal at the end. Reports the first
    failing step and its unmet condition."""
    domain = engine_or_domain if isinstance(engine_or_domain, Domain) else domain_for(engine_or_domain)
    engine = domain.engine
    if isinstance(problem_or_initial_state, str):
        state, pgoal = problem_of(engine, domain, problem_or_initial_state)
        goal = pgoal if goal is None else goal
    elif isinstance(problem_or_initial_state, State):
        state = problem_or_initial_state
    else:
        state = domain.state(problem_or_initial_state)
    run = domain.replay(state, plan)
    if not run.ok:
        i, term, check = run.failed_at + 1, run.failed_op, run.check
        cond = writeq(check.condition) if check.condition is not None else None
        return Validation(False, i - 1, i, writeq(term), cond, check.section,
                          f"step {i} {writeq(term)}: {check.message}", run.state)
    state = run.state
    if goal is not None and not domain.goal_holds(state, goal):
        unmet = [writeq(g) for g in (to_list(goal) or [goal]) if not domain.holds(state, g)]
        return Validation(False, len(plan), None, None, ", ".join(unmet), "Goal",
                          "goal not reached: " + ", ".join(unmet), state)
    return Validation(True, len(plan), final_state=state, goal_met=goal is not None)


# ---------------------------------------------------------------------------
# engines
def domain_for(engine: Engine) -> Domain:
    """The engine's planning domain, made once and kept on the engine itself
    (a module table keyed by id() kept every engine ever planned on alive)."""
    d = getattr(engine, "planning_domain", None)
    if d is None:
        d = engine.planning_domain = Domain(engine)
    return d


_DEFAULT: Engine | None = None


def default_problem(engine: Engine) -> str:
    """The problem the kb names with default_problem/1, else its first problem."""
    named = facts_of(engine, "default_problem", None)
    if named:
        return problem_name(named[0][0])
    names = problem_names(engine)
    if not names:
        raise PlanningError("the kb defines no problem (problem/2)")
    return names[0]


def plan_problem(problem: str | None = None, kb_files: Sequence[str] = (), strategy: str = "astar",
                 engine: Engine | None = None, **kw: Any) -> PlanResult:
    """Plan a named problem with the shipped kb (plus `kb_files`)."""
    global _DEFAULT
    if engine is None:
        if kb_files:
            engine = load_engine(kb_files)
        else:
            if _DEFAULT is None:
                _DEFAULT = load_engine()
            engine = _DEFAULT
    domain = domain_for(engine)
    problem = problem if problem is not None else default_problem(engine)
    init, goal = problem_of(engine, domain, problem)
    return plan_search(domain, init, goal, strategy, problem=problem, **kw)
