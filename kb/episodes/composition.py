"""Several faults found at once: the retrieved skeleton composed over them.

The inspection that found one defective component may have found others
(failure_observation/3 of a situation; the supervisor's belief check). The
episode retrieved for the diagnosis knows how to recover from one fault of
its kind; the kb's co_diagnosis/3 (diagnoses.kb) names the other faults of
the same kind that hold in the failure state, from failure_diagnosis/4 and
diagnosis_condition/2 alone. The composed skeleton keeps the steps about the
failed operation once -- the ground steps every instance shares at its
start and at its end (put down what the gripper holds; pick it and assemble
it again) -- and between them one copy of the steps about each fault, each
copy with variables of its own. A later copy's steps that name no variable
(take this component off, put it down) are optional: the earlier faults'
steps may have done them already, the component taken off among the
other's contacts. The faults' order matters, so each order is a candidate
of its own, at most ORDERS of them: the diagnosed fault first, then the
order the kb's co_diagnosis_first/2 gives (a fault whose recovery takes
another's component off comes before it: its steps put that one back too),
or where that is the same, the reverse; the planner
tries them after the skeleton alone (kb.episodes.recovery), and only with an
estimate that knows nothing of assemblies: the kb's leads the complete
search to the shortest recovery, which one fault after the other is not.
"""
from __future__ import annotations

from typing import Any

from recall.kb.episodes.clustering import Cluster, Item, Step, skeleton_from_term
from recall.kb.episodes.learning import Episode
from recall.kb.state import State
from recall.lang import Engine, writeq
from recall.lang.terms import Struct, Var, copy_term, mklist, resolve, variables_of

MAX_FAULTS = 4      # faults composed at most (the diagnosed one and three more)
ORDERS = 2          # orders of the faults tried: the diagnosed first, then the reverse


def co_diagnoses(engine: Engine, failure: State, failed_op: Any, diagnosis: Any) -> list[Any]:
    """The other faults of the diagnosis' kind that hold in the failure
    state, in a fixed order; [] when the kb has no co_diagnosis/3."""
    if ("co_diagnosis", 3) not in engine.preds or diagnosis is None:
        return []
    other = Var()
    found: dict[str, Any] = {}
    with engine.overlay(failure):
        solutions = engine.run(Struct("co_diagnosis", (diagnosis, failed_op, other)))
        try:
            for _ in solutions:
                term = resolve(other)
                if not variables_of(term):
                    found.setdefault(writeq(term), term)
                if len(found) >= MAX_FAULTS - 1:
                    break
        finally:
            solutions.close()       # its bindings undone inside the overlay
    return [found[k] for k in sorted(found)]


def compose(instances: list[Episode]) -> Episode | None:
    """One skeleton over the instances of one episode bound to several
    faults; None when they share no step about the failed operation (then
    nothing says where one fault's steps end and the next one's begin)."""
    n = min(len(inst.skeleton) for inst in instances)
    first = instances[0].skeleton
    head = 0
    while head < n and _shared(instances, head):
        head += 1
    tail = 0
    while tail < n - head and _shared(instances, -1 - tail):
        tail += 1
    if head + tail == 0:
        return None
    middle: list[Item] = []
    for k, inst in enumerate(instances):
        copy = _fresh(inst.skeleton[head:len(inst.skeleton) - tail])
        for item in copy if k else ():
            # a later fault's own steps (all bound) may have been done by an
            # earlier fault's: its component taken off among the other's contacts
            if _fixed(item):
                item.optional = True
        middle.extend(copy)
    skeleton = list(first[:head]) + middle + list(first[len(first) - tail:])
    return Episode(instances[0].fop, instances[0].fdg, skeleton, None, [], {})


def first_order(engine: Engine, failure: State, faults: list[Any]) -> list[int]:
    """The faults' positions in the order the kb's co_diagnosis_first/2
    gives, proved in the failure state: each fault after those the kb puts
    before it, in the order given otherwise (and where the kb's order has a
    cycle); the order given when the kb has no co_diagnosis_first/2."""
    left = list(range(len(faults)))
    if ("co_diagnosis_first", 2) not in engine.preds or len(faults) < 2:
        return left
    before: dict[int, set[int]] = {j: set() for j in left}
    with engine.overlay(failure):
        for i in left:
            for j in left:
                if i != j and engine.once(Struct("co_diagnosis_first", (faults[i], faults[j]))):
                    before[j].add(i)
    out = []
    while left:
        free = next((j for j in left if not before[j] & set(left)), left[0])
        out.append(free)
        left.remove(free)
    return out


def orders(instances: list[Episode], first: list[int] | None = None) -> list[list[Episode]]:
    """The orders of the faults to try: as given (the diagnosed fault
    first), then `first` (positions: first_order's) where it differs,
    else the reverse."""
    if len(instances) < 2:
        return [instances]
    if first is not None and first != list(range(len(instances))):
        return [instances, [instances[i] for i in first]][:ORDERS]
    return [instances, instances[::-1]][:ORDERS]


def _fixed(item: Item) -> bool:
    """A step that names no variable: about the failed operation alone."""
    return isinstance(item, Step) and not variables_of(Struct("s", (item.op, mklist(item.features))))


def _shared(instances: list[Episode], i: int) -> bool:
    """Whether item i of every instance is the same step naming no variable
    (about the failed operation alone, whichever fault the instance is of)."""
    step = instances[0].skeleton[i]
    if not _fixed(step):
        return False
    text = writeq(step.to_term())
    return all(isinstance(inst.skeleton[i], Step) and writeq(inst.skeleton[i].to_term()) == text
               for inst in instances[1:])


def _fresh(items: list[Item]) -> list[Item]:
    """The items with variables of their own, shared among them as before."""
    copied = copy_term(mklist([item.to_term() for item in items]))
    out = skeleton_from_term(copied)
    for new, old in zip(out, items):
        if isinstance(old, Cluster) and isinstance(new, Cluster):
            new.repetitions = old.repetitions
    return out
