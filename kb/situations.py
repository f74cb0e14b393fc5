"""Failure situations (DESIGN.md §5): the states a failure leaves behind.

A situation file holds, as facts,

    failure_situation(Id, Problem, Diagnosis, FailedOp).
    plan_before_failure(Id, Problem, [Op, ...]).
    recovery_demonstration(Id, [Op, ...]).        % optional

Replaying the plan from the problem's initial state gives the state before
the failure; the diagnosis (failure_diagnosis/4 in diagnoses.kb) updates it
into the failure state -- none of the failed operation's effects took place;
and the failed operation applied to the state before the failure gives the
goal of the recovery: the state the nominal plan expected, up to which object
represents a component and up to replaced parts left on the table.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from recall.lang import Engine, RecallError, writeq
from recall.lang.terms import Atom, Struct, Var, resolve, to_list

from .planner import Domain, domain_for, problem_of
from .state import State


class SituationError(RecallError):
    """A situation that cannot be set up; the message says which step or fact and why."""


@dataclass
class Situation:
    id: str
    problem: str
    diagnosis: Any              # ground, e.g. defective_assembly('obj_#66', sp1, cranfield, fix_1)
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
    return [writeq(s["I"]) for s in engine.solve_text("failure_situation(I, _, _, _)")]


def build_situation(engine: Engine, sid: str | None = None, source: str = "") -> Situation:
    """The situation `sid` (the only one loaded when None)."""
    domain = domain_for(engine)
    ids = situation_ids(engine)
    if not ids:
        raise SituationError(f"{source or 'kb'}: no failure_situation/4 fact")
    if sid is None:
        if len(ids) > 1:
            raise SituationError(f"{source}: several situations ({', '.join(ids)}); name one")
        sid = ids[0]
    if sid not in ids:
        raise SituationError(f"{source}: no situation {sid} (have {', '.join(ids)})")
    sol = engine.once_text(f"failure_situation({sid}, P, D, F)")
    problem, diagnosis, failed = writeq(sol["P"]), sol["D"], sol["F"]
    plan_sol = engine.once_text(f"plan_before_failure({sid}, _, Plan)")
    if plan_sol is None:
        raise SituationError(f"{source}: situation {sid} has no plan_before_failure/3")
    plan = to_list(plan_sol["Plan"])
    if plan is None:
        raise SituationError(f"{source}: plan_before_failure of {sid} is not a list")
    demo = None
    if ("recovery_demonstration", 2) in engine.preds:
        d = engine.once_text(f"recovery_demonstration({sid}, Demo)")
        if d is not None:
            demo = to_list(d["Demo"])
            if demo is None:
                raise SituationError(f"{source}: recovery_demonstration of {sid} is not a list")
    state, _goal = problem_of(engine, domain, problem)
    for i, op in enumerate(plan, 1):
        check, step = domain.check_step(state, op)
        if not check.ok:
            raise SituationError(f"{source}: plan before failure, step {i} {writeq(op)}: {check.message}")
        state = domain.apply(state, step)
    before = state
    check, step = domain.check_step(before, failed)
    if not check.ok:
        raise SituationError(f"{source}: the failed operation {writeq(failed)} is not applicable in the "
                             f"state before the failure: {check.message}")
    expected = domain.apply(before, step)
    delete, add = diagnosis_updates(engine, diagnosis, failed, source)
    failure = before.apply([f for f in delete if f in before.facts], add)
    return Situation(sid, problem, diagnosis, failed, plan, demo, before, failure, expected,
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
# The recovery goal: the expected state, up to equivalence.

def leftovers(state: State, expected: State) -> set[Any]:
    """Objects the recovery may leave on the table: on the table now, not in the
    expected state's table, and either defective or not part of the expected
    state at all (parts that were replaced, or fetched and not used)."""
    expected_table = {f.args[0] for f in expected.facts if type(f) is Struct and f.name == "object_on_table"}
    mentioned = set()
    for f in expected.facts:
        if type(f) is Struct:
            mentioned.update(a for a in f.args if type(a) is Atom)
    defective = {f.args[0] for f in state.facts if type(f) is Struct and f.name == "defective"}
    out = set()
    for f in state.facts:
        if type(f) is Struct and f.name == "object_on_table":
            o = f.args[0]
            if o not in expected_table and (o in defective or o not in mentioned):
                out.add(o)
    return out


def without(state: State, objects: set[Any]) -> State:
    if not objects:
        return state
    return State(f for f in state.facts if not (type(f) is Struct and any(a in objects for a in f.args)))


def stock(state: State, types: set[Any]) -> set[Any]:
    """Objects of the given part types waiting in a pallet or a feeder."""
    typed = {f.args[0] for f in state.facts
             if type(f) is Struct and f.name == "object_type" and f.args[1] in types}
    return {f.args[0] for f in state.facts
            if type(f) is Struct and f.name in ("part_in_pallet", "part_available_in_feeder")
            and f.args[0] in typed}


class RecoveryGoal:
    """Equivalence to the expected state by canonical signatures: objects of a
    type in the same place are interchangeable (a new side plate may stand for
    sp1); the leftovers on the table are not looked at; and the stock of the
    part types being replaced may have given the replacements."""

    def __init__(self, domain: Domain, expected: State, replaced_types: set[Any] | None = None) -> None:
        self.domain = domain
        self.expected = expected
        self.types = replaced_types or set()
        self.target = domain.signature(without(expected, stock(expected, self.types)))
        # Facts that name no object must be there as they are: a cheap test
        # that rules out most states before any signature is computed.
        objects = {f.args[0] for f in expected.facts if type(f) is Struct and f.name == "object_type"}
        self.required = frozenset(f for f in expected.facts
                                  if type(f) is not Struct or not any(a in objects for a in f.args))

    @classmethod
    def of(cls, domain: Domain, situation: Situation) -> RecoveryGoal:
        defective = {f.args[0] for f in situation.failure.facts
                     if type(f) is Struct and f.name == "defective"}
        types = {f.args[1] for f in situation.failure.facts
                 if type(f) is Struct and f.name == "object_type" and f.args[0] in defective}
        return cls(domain, situation.expected, types)

    def reached(self, state: State) -> bool:
        if not self.required <= state.facts:
            return False
        gone = leftovers(state, self.expected) | stock(state, self.types)
        return self.domain.signature(without(state, gone)) == self.target
