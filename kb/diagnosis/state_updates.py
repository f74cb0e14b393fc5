"""Each diagnosis's state update (its delete and add lists), learned from the
fault campaign's belief-against-sensor disagreements (the paper's §3.1
post-processing), and compared with the hand-written ones of diagnoses.kb.

For one failure: the believed state before the failed operation, S, is
checked against the presence sensors at the failure (monitoring.kb's
belief_sensor/2). A fact of S whose removal takes away a disagreement is
deleted; for a sensor that still disagrees, a fluent that belief_sensor/2
says would give the value the sensor read is added, its free arguments
taken from the deleted facts and the failed operation. What the sensors do
not see (a defect, a broken tool, a part on the table) cannot be learned
this way: the learned lists say only what the sensors tell.

The lists are lifted over the failed operation (its arguments become
Op1, Op2, ...; a constant that is none of them is `_`), so that failures of
one class on different objects give the same update. A class's update is
learned when every failure of it gives the same lifted lists; it agrees
with the hand-written one when that, lifted the same way, is the same set,
and confirms it when it is within it (the sensors see part of the update
and contradict none of it). The hand-written lists stay in use: the learned
ones replace them only where they agree, which on the shipped campaign no
class does, since presence sensors cannot see a defect, a breakdown or a
part lying on the table (`recall diagnose eval` prints both).
"""
from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from itertools import product
from typing import Any

from recall.kb.state import State
from recall.lang import writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve, substitute, to_list, variables_of


@dataclass
class ClassUpdate:
    """The learned and the hand-written update of one diagnosis class."""

    label: str
    failures: int = 0
    learned: list[tuple[tuple[str, ...], tuple[str, ...]]] = field(default_factory=list)   # per failure
    handwritten: list[tuple[tuple[str, ...], tuple[str, ...]]] = field(default_factory=list)
    unexplained: int = 0                       # failures whose sensors the learned update does not explain

    @property
    def consistent(self) -> bool:
        return bool(self.learned) and len(set(self.learned)) == 1

    @property
    def confirms(self) -> bool:
        """Learned the same on every failure, and within the hand-written lists:
        what the sensors tell, the hand-written update says too."""
        if not self.consistent or len(set(self.handwritten)) != 1:
            return False
        (ld, la), (hd, ha) = self.learned[0], self.handwritten[0]
        return set(ld) <= set(hd) and set(la) <= set(ha)

    @property
    def agrees(self) -> bool:
        """Learned the same on every failure, and the hand-written lists are that."""
        return self.consistent and set(self.handwritten) == {self.learned[0]}

    def to_json(self) -> dict[str, Any]:
        def shown(u: list) -> dict[str, list[str]] | None:
            return {"delete": list(u[0][0]), "add": list(u[0][1])} if u and len(set(u)) == 1 else None
        return {"class": self.label, "failures": self.failures, "learned": shown(self.learned),
                "handwritten": shown(self.handwritten), "consistent": self.consistent, "agrees": self.agrees,
                "confirms": self.confirms,
                "unexplained": self.unexplained}


def lift(facts: Iterable[Any], op: Any) -> tuple[str, ...]:
    """Fact texts with the failed operation's arguments as Op1, Op2, ... and other constants `_`."""
    op = deref(op)
    names = {writeq(a): f"Op{i}" for i, a in reversed(list(enumerate(op.args, 1)))} if type(op) is Struct else {}

    def text(t: Any) -> str:
        t = deref(t)
        if type(t) is Var:
            return "_"
        if type(t) is Struct:
            return f"{t.name}({','.join(text(a) for a in t.args)})"
        return names.get(writeq(t), "_")

    return tuple(sorted({text(f) for f in facts}))


def learn_update(monitor: Any, state: State, op: Any, presence: dict[str, Any]) -> tuple[list[Any], list[Any], bool]:
    """(delete, add, explained) for one failure: the facts the sensors say
    went and came, and whether the updated state agrees with every sensor."""
    base = monitor.check_belief(state, presence)
    if not base:
        return [], [], True
    facts = list(state.facts)
    dels = [f for f in facts if len(monitor.check_belief(State([g for g in facts if g is not f]), presence)) < len(base)]
    kept = State([f for f in facts if all(f is not d for d in dels)])
    adds: list[Any] = []
    constants = _constants(dels + [op])
    types = _types(monitor.engine, facts)
    for dev in base:
        now = len(monitor.check_belief(State(list(kept.facts) + adds), presence))
        for cand in _candidates(monitor.engine, dev, constants, types):
            trial = State(list(kept.facts) + adds + [cand])
            if len(monitor.check_belief(trial, presence)) <= now and _sensor_reads(monitor, trial, dev, presence):
                adds.append(cand)
                break
    final = State(list(kept.facts) + adds)
    return dels, adds, not monitor.check_belief(final, presence)


def _sensor_reads(monitor: Any, state: State, dev: Any, presence: dict[str, Any]) -> bool:
    """The state predicts, for the deviation's sensor, what it read."""
    e = monitor.engine
    s, v = Var(), Var()
    with e.overlay(state):
        for _ in e.run(Struct("belief_sensor", (s, v))):
            if writeq(resolve(s)) == dev.sensor and writeq(resolve(v)) == dev.got:
                return True
    return False


def _constants(terms: Iterable[Any]) -> list[Any]:
    out: list[Any] = []
    for t in terms:
        t = deref(t)
        for a in (t.args if type(t) is Struct else ()):
            a = deref(a)
            if type(a) is not Struct and type(a) is not Var and all(a != x for x in out):
                out.append(a)
    return out


def _types(engine: Any, facts: list[Any]) -> dict[str, set[str]]:
    """The types each constant of the state has, read from the argument
    types of the fluents it appears in (the operators' typing)."""
    from recall.kb.planning.planner import domain_for
    signatures = domain_for(engine).fluents
    out: dict[str, set[str]] = {}
    for f in facts:
        f = deref(f)
        sig = signatures.get((f.name, len(f.args))) if type(f) is Struct else None
        for a, ty in zip(f.args if sig else (), sig or ()):
            out.setdefault(writeq(deref(a)), set()).add(ty)
    return out


def _candidates(engine: Any, dev: Any, constants: list[Any], types: dict[str, set[str]]) -> list[Any]:
    """Fluent facts that belief_sensor/2 maps to the value the sensor read,
    their free arguments constants of the right type."""
    from recall.kb.planning.planner import domain_for
    signatures = domain_for(engine).fluents
    from recall.lang import read_term
    sensor, _ = read_term(dev.sensor)
    sensed, _ = read_term(dev.got)
    body = Var()
    out: list[Any] = []
    for _ in engine.run(Struct("clause", (Struct("belief_sensor", (sensor, sensed)), body))):
        b = resolve(body)
        if type(b) is not Struct or b.name in (",", ";", "->", "\\+"):
            continue
        free = variables_of(b)
        sig = signatures.get((b.name, len(b.args)), ())
        wanted = {id(deref(a)): ty for a, ty in zip(b.args, sig) if type(deref(a)) is Var}
        for values in product(constants, repeat=len(free)):
            if all(wanted.get(id(v)) in types.get(writeq(x), ()) for v, x in zip(free, values) if id(v) in wanted):
                out.append(substitute(b, {id(v): x for v, x in zip(free, values)}))
    return out


def handwritten(engine: Any, label: str, op: Any) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """The lifted delete and add lists of failure_diagnosis/4 for the class `label` on `op`."""
    d, dl, al = Var(), Var(), Var()
    for _ in engine.run(Struct("failure_diagnosis", (d, op, dl, al))):
        dv = deref(d)
        if type(dv) in (Struct, Atom) and dv.name == label:
            return lift(to_list(resolve(dl)) or [], op), lift(to_list(resolve(al)) or [], op)
    return None


def learn_updates(monitor: Any, examples: Iterable[Any]) -> list[ClassUpdate]:
    """Per diagnosis class met in the campaign: the updates learned from its failures."""
    by: dict[str, ClassUpdate] = {}
    for ex in examples:
        if ex.event is None or ex.state is None or not ex.label:
            continue
        u = by.setdefault(ex.label, ClassUpdate(ex.label))
        u.failures += 1
        op = ex.event.task_op
        dels, adds, explained = learn_update(monitor, ex.state, op, ex.event.reading.presence)
        u.learned.append((lift(dels, op), lift(adds, op)))
        u.unexplained += not explained
        hw = handwritten(monitor.engine, ex.label, op)
        if hw is not None:
            u.handwritten.append(hw)
    return sorted(by.values(), key=lambda u: u.label)
