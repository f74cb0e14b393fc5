"""Failure situations (DESIGN.md §5): the states a failure leaves behind.

A situation file holds, as facts,

    failure_situation(Id, Problem, Diagnosis, FailedOp).
    plan_before_failure(Id, Problem, [Op, ...]).
    recovery_demonstration(Id, [Op, ...]).        % optional
    failure_observation(Id, Del, Add).            % optional: more than the diagnosis says

Replaying the plan from the problem's initial state gives the state before
the failure; the diagnosis (failure_diagnosis/4 in diagnoses.kb) updates it
into the failure state -- none of the failed operation's effects took place;
and the failed operation applied to the state before the failure gives the
goal of the recovery: the state the nominal plan expected, up to which object
represents a component and up to replaced parts left on the table.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recall.kb.operators import facts_of
from recall.kb.planning.planner import Domain, domain_for, problem_of
from recall.kb.state import State
from recall.lang import Engine, RecallError, writeq
from recall.lang.terms import Atom, Struct, Var, functor_key, resolve, to_list, variables_of


class SituationError(RecallError):
    """A situation that cannot be set up; the message says which step or fact and why."""


@dataclass
class Situation:
    id: str
    problem: str
    diagnosis: Any              # ground, e.g. defective_assembly(Obj, Comp, Prod, Fix)
    failed_op: Any              # ground
    plan_before: list[Any]
    demonstration: list[Any] | None
    before: State               # state before the failed operation
    failure: State              # the failure state
    expected: State             # what the nominal plan expected after the failed operation
    diagnosis_delete: list[Any]
    diagnosis_add: list[Any]
    source: str = ""

    @property
    def key(self) -> tuple[Any, Any]:
        return self.failed_op, self.diagnosis


def situation_ids(engine: Engine) -> list[str]:
    if ("failure_situation", 4) not in engine.preds:
        return []
    return [writeq(i) for i, *_ in facts_of(engine, "failure_situation", None, None, None, None)]


def build_situation(engine: Engine, sid: str | None = None, source: str = "") -> Situation:
    """The situation `sid` of the loaded facts (the only one loaded when None)."""
    ids = situation_ids(engine)
    if not ids:
        raise SituationError(f"{source or 'kb'}: no failure_situation/4 fact")
    if sid is None:
        if len(ids) > 1:
            raise SituationError(f"{source}: several situations ({', '.join(ids)}); name one")
        sid = ids[0]
    if sid not in ids:
        raise SituationError(f"{source}: no situation {sid} (have {', '.join(ids)})")
    key = next(i for i, *_ in facts_of(engine, "failure_situation", None, None, None, None) if writeq(i) == sid)
    _, problem, diagnosis, failed = facts_of(engine, "failure_situation", key, None, None, None)[0]
    problem = writeq(problem)
    plans = facts_of(engine, "plan_before_failure", key, None, None)
    if not plans:
        raise SituationError(f"{source}: situation {sid} has no plan_before_failure/3")
    plan = to_list(plans[0][2])
    if plan is None:
        raise SituationError(f"{source}: plan_before_failure of {sid} is not a list")
    demo = None
    demos = facts_of(engine, "recovery_demonstration", key, None)
    if demos:
        demo = to_list(demos[0][1])
        if demo is None:
            raise SituationError(f"{source}: recovery_demonstration of {sid} is not a list")
    extra: tuple[list, list] = ([], [])
    observed = facts_of(engine, "failure_observation", key, None, None)
    if observed:
        extra = (to_list(observed[0][1]), to_list(observed[0][2]))
        if extra[0] is None or extra[1] is None:
            raise SituationError(f"{source}: failure_observation of {sid} needs two lists")
    return make_situation(engine, problem, plan, failed, diagnosis, demo, sid, source, extra)


def make_situation(engine: Engine, problem: str, plan: list[Any], failed: Any, diagnosis: Any,
                   demonstration: list[Any] | None = None, sid: str = "situation", source: str = "",
                   observed: tuple[list[Any], list[Any]] = ([], [])) -> Situation:
    """A situation built in memory: replay `plan` (terms or texts) from the
    problem's initial state, apply the diagnosis of the failed operation and
    the `observed` (delete, add) updates beyond it (another part found
    defective at the same inspection, say). Raises SituationError naming the
    step or fact that does not fit the kb."""
    from recall.kb.planning.planner import parse_op
    domain = domain_for(engine)
    failed = parse_op(failed, engine) if isinstance(failed, str) else resolve(failed)
    diagnosis = parse_op(diagnosis, engine) if isinstance(diagnosis, str) else resolve(diagnosis)
    plan = [parse_op(op, engine) if isinstance(op, str) else op for op in plan]
    where = f"{source}: " if source else ""
    state, _goal = problem_of(engine, domain, problem)
    run = domain.replay(state, plan)
    if not run.ok:
        raise SituationError(f"{where}plan before failure, step {run.failed_at + 1} {writeq(run.failed_op)}: "
                             f"{run.check.message}")
    before = run.state
    check, step = domain.check_step(before, failed)
    if not check.ok:
        raise SituationError(f"{where}the failed operation {writeq(failed)} is not applicable in the "
                             f"state before the failure: {check.message}")
    expected = domain.apply(before, step)
    delete, add = diagnosis_updates(engine, diagnosis, failed, source)
    delete = delete + [resolve(f) for f in observed[0]]
    add = add + [resolve(f) for f in observed[1]]
    for f in add:
        k = functor_key(f)
        if k not in domain.fluents:
            raise SituationError(f"{where}the failure state would hold {writeq(f)}, "
                                 f"which is not a fluent of the kb (fluent/1)")
        if variables_of(f):
            raise SituationError(f"{where}the failure state would hold {writeq(f)}, which is not ground")
    failure = before.apply([f for f in delete if f in before.facts], add)
    return Situation(sid, problem, diagnosis, failed, plan, demonstration, before, failure, expected,
                     delete, add, source)


def diagnosis_updates(engine: Engine, diagnosis: Any, failed: Any, source: str = "") -> tuple[list, list]:
    """The delete and add lists of the failure_diagnosis/4 matching (diagnosis, failed op)."""
    d, o, dl, al = Var(), Var(), Var(), Var()
    goal = Struct("failure_diagnosis", (d, o, dl, al))
    if ("failure_diagnosis", 4) not in engine.preds:
        raise SituationError("no failure_diagnosis/4 in the kb (diagnoses.kb)")
    for _ in engine.run(Struct(",", (Struct("=", (d, diagnosis)), Struct(",", (Struct("=", (o, failed)), goal))))):
        delete, add = to_list(resolve(dl)), to_list(resolve(al))
        if delete is None or add is None or any(v for v in (delete + add) if _has_vars(v)):
            raise SituationError(f"{source}: the diagnosis {writeq(diagnosis)} leaves its state updates unbound")
        return delete, add
    raise SituationError(f"{source}: no failure_diagnosis/4 for {writeq(diagnosis)} after {writeq(failed)}")


def _has_vars(t: Any) -> bool:
    from recall.lang.terms import variables_of
    return bool(variables_of(t))


# ---------------------------------------------------------------------------
# The recovery goal: the expected state, up to equivalence. Which fluents
# place an object where the recovery may leave a replaced part, which hold
# the stock a replacement may come from, which mark an object unusable and
# which give its type, and which types of object may never be left behind, is
# kb data (recovery_leftover_place/1, recovery_stock_place/1,
# unusable_object/1, object_type_fluent/1, recovery_clears_type/1 in
# planning.kb).

@dataclass
class GoalVocabulary:
    leftover: frozenset           # fluent names of the places replaced parts may be left in
    stock: frozenset              # fluent names of the places stock waits in
    unusable: frozenset           # fluent names that mark an object unusable (defective)
    typed: str                    # the fluent giving an object's part type
    cleared: frozenset = frozenset()   # object types a recovery must take away (foreign objects)

    @classmethod
    def of(cls, engine: Engine) -> GoalVocabulary:
        def names(pred: str) -> frozenset:
            if (pred, 1) not in engine.preds:
                return frozenset()
            return frozenset(writeq(x) for (x,) in facts_of(engine, pred, None))
        typed = names("object_type_fluent")
        return cls(names("recovery_leftover_place"), names("recovery_stock_place"), names("unusable_object"),
                   next(iter(typed)) if typed else "object_type", names("recovery_clears_type"))


class Leftovers:
    """Objects the recovery may leave behind: in a leftover place now, not in
    that place in the expected state, and either unusable or not part of the
    expected state at all (parts that were replaced, or fetched and not used)
    -- but never an object of a type the recovery must clear away, and never
    one that stands for an object the expected state has in that place: the
    sound objects of a part type the expected state leaves there (a spare put
    on the table for later) are wanted by number, whichever objects they are.
    What it reads of the expected state is read once: the goal test asks it
    of every state that might be a goal."""

    def __init__(self, expected: State, vocab: GoalVocabulary) -> None:
        self.vocab = vocab
        typed = vocab.typed
        type_of_expected = {f.args[0]: f.args[1] for f in expected.facts if type(f) is Struct and f.name == typed}
        self.expected_left: set[Any] = set()
        self.wanted: dict[tuple, int] = {}
        for f in expected.facts:
            if type(f) is Struct and f.name in vocab.leftover:
                o = f.args[0]
                self.expected_left.add(o)
                key = (f.name, f.args[1:], type_of_expected.get(o))
                self.wanted[key] = self.wanted.get(key, 0) + 1
        self.mentioned: set[Any] = set()
        for f in expected.facts:
            if type(f) is Struct:
                self.mentioned.update(a for a in f.args if type(a) is Atom)

    def __call__(self, state: State) -> set[Any]:
        vocab = self.vocab
        typed = vocab.typed
        type_of = {f.args[0]: f.args[1] for f in state.facts if type(f) is Struct and f.name == typed}
        cleared = {o for o, t in type_of.items() if writeq(t) in vocab.cleared} if vocab.cleared else set()
        expected_left, mentioned = self.expected_left, self.mentioned
        wanted = dict(self.wanted)
        unusable = {f.args[0] for f in state.facts if type(f) is Struct and f.name in vocab.unusable}
        candidates: dict[tuple, list[Any]] = {}
        for f in state.facts:
            if type(f) is Struct and f.name in vocab.leftover:
                o = f.args[0]
                key = (f.name, f.args[1:], type_of.get(o))
                if o in expected_left or o in cleared or (o not in unusable and o in mentioned):
                    wanted[key] = wanted.get(key, 0) - 1
                else:
                    candidates.setdefault(key, []).append(o)
        out = set()
        for key, objects in candidates.items():
            room = wanted.get(key, 0)
            for o in sorted(objects, key=writeq):
                if room > 0 and o not in unusable:
                    room -= 1
                else:
                    out.add(o)
        return out


def without(state: State, objects: set[Any]) -> State:
    if not objects:
        return state
    return State(f for f in state.facts if not (type(f) is Struct and any(a in objects for a in f.args)))


def stock(state: State, types: set[Any], vocab: GoalVocabulary) -> set[Any]:
    """Objects of the given part types waiting in a stock place."""
    typed = {f.args[0] for f in state.facts
             if type(f) is Struct and f.name == vocab.typed and f.args[1] in types}
    return {f.args[0] for f in state.facts
            if type(f) is Struct and f.name in vocab.stock and f.args[0] in typed}


class RecoveryGoal:
    """Equivalence to the expected state by canonical signatures: objects of a
    type in the same place are interchangeable (a new object of its part type
    may stand for a component); the leftovers are not looked at; and the stock of the part types
    being replaced may have given the replacements."""

    def __init__(self, domain: Domain, expected: State, replaced_types: set[Any] | None = None) -> None:
        self.domain = domain
        self.vocab = GoalVocabulary.of(domain.engine)
        self.expected = expected
        self.types = replaced_types or set()
        self.target = domain.signature(without(expected, stock(expected, self.types, self.vocab)))
        self.leftovers = Leftovers(expected, self.vocab)
        # Facts that name no object must be there as they are: a cheap test
        # that rules out most states before any signature is computed.
        objects = {f.args[0] for f in expected.facts if type(f) is Struct and f.name == self.vocab.typed}
        self.required = frozenset(f for f in expected.facts
                                  if type(f) is not Struct or not any(a in objects for a in f.args))

    @staticmethod
    def replaced_types(failure: State, vocab: GoalVocabulary | None = None,
                       expected: State | None = None) -> set[Any]:
        """The part types of the unusable objects of a failure state -- of
        those the expected state does not already have unusable: a part
        replaced by an earlier recovery stays in the belief, unusable, and
        its type is not replaced again by a later failure's recovery."""
        unusable = vocab.unusable if vocab is not None else frozenset({"defective"})
        typed = vocab.typed if vocab is not None else "object_type"
        bad = {f.args[0] for f in failure.facts if type(f) is Struct and f.name in unusable}
        if expected is not None:
            bad -= {f.args[0] for f in expected.facts if type(f) is Struct and f.name in unusable}
        return {f.args[1] for f in failure.facts if type(f) is Struct and f.name == typed and f.args[0] in bad}

    @classmethod
    def of(cls, domain: Domain, situation: Situation) -> RecoveryGoal:
        return cls(domain, situation.expected, goal_of(situation, domain))

    def shortage(self, failure: State, new_objects: int, fed: set[Any]) -> str | None:
        """Why the failure state cannot reach the goal for want of objects, or
        None: every sound object of a replaced type that the expected state
        has outside the stock must be matched by a sound object of that type
        (a leftover or a defective one cannot stand for it), and there are
        only the sound ones of the failure state and, for a type a feeder
        supplies, the `new_objects` a plan may create."""
        vocab = self.vocab
        in_stock = {f.args[0] for f in self.expected.facts if type(f) is Struct and f.name in vocab.stock}
        unusable = {f.args[0] for f in failure.facts if type(f) is Struct and f.name in vocab.unusable}
        # an object the expected state has unusable (a part an earlier recovery
        # replaced, left where it was put) is wanted by nobody
        in_stock |= {f.args[0] for f in self.expected.facts if type(f) is Struct and f.name in vocab.unusable}
        for part in sorted(self.types, key=writeq):
            wanted = sorted((f.args[0] for f in self.expected.facts if type(f) is Struct and f.name == vocab.typed
                             and f.args[1] == part and f.args[0] not in in_stock), key=writeq)
            sound = [f.args[0] for f in failure.facts if type(f) is Struct and f.name == vocab.typed
                     and f.args[1] == part and f.args[0] not in unusable]
            have = len(sound) + (new_objects if part in fed else 0)
            if len(wanted) > have:
                return (f"the expected state has {len(wanted)} sound {writeq(part)} outside the stock "
                        f"({', '.join(writeq(o) for o in wanted)}); the cell has {len(sound)} sound "
                        f"{writeq(part)}" + ("" if part in fed else " and no feeder supplies one"))
        return None

    def reached(self, state: State) -> bool:
        if not self.required <= state.facts:
            return False
        gone = self.leftovers(state) | stock(state, self.types, self.vocab)
        return self.domain.signature(without(state, gone)) == self.target


def goal_of(situation: Situation, domain: Domain | None = None) -> set[Any]:
    """The part types a situation's recovery replaces."""
    vocab = GoalVocabulary.of(domain.engine) if domain is not None else None
    return RecoveryGoal.replaced_types(situation.failure, vocab, situation.expected)


def write_recovery_pddl(engine: Engine, situation: Situation, outdir: str) -> tuple[Path, Path]:
    """The recovery problem of `situation` as PDDL, with its recovery goal
    written out (planning.pddl.write_recovery_problem says how)."""
    from recall.kb.planning.pddl import write_recovery_problem
    return write_recovery_problem(engine, situation, RecoveryGoal.of(domain_for(engine), situation), outdir)
