"""Scripted recovery demonstrations: what an operator would show, as kb data.

A demonstration file (kb/demonstrations/*.kb, or any file given to
`--operator FILE`) holds facts

    demonstration(Name, FailedOp, Diagnosis, Conditions, Steps).

FailedOp and Diagnosis are templates matched (by unification) against the
failure; Conditions are proved in the believed failure state, in order, and
bind the rest of the variables (the objects on top of the defective part,
say); a condition `fresh(X)` binds X to a new object name. Steps are the
task operations of the recovery, ground once the conditions are proved. The
first demonstration whose steps all apply to the failure state and reach the
state the nominal plan expected is the one shown.

A condition that runs out of a resource (the memory budget, Python's stack)
is no answer about the cell: that demonstration is skipped for the failure,
with a warning on stderr naming its file:line and the condition, and the
reason is among those the run gives when no demonstration fits. Nothing is
shown or learned from it; the other demonstrations are tried as usual.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from recall.kb import KB_DIR
from recall.kb.episodes.situations import RecoveryGoal
from recall.kb.planning.grounding import FRESH_PREFIX, next_fresh
from recall.kb.planning.planner import Domain
from recall.kb.state import State
from recall.lang import PrologError, RecallError, writeq
from recall.lang.errors import read_source
from recall.lang.terms import Atom, Struct, deref, resolve, to_list, variables_of

DEMONSTRATIONS_DIR = KB_DIR / "demonstrations"


class DemonstrationFileError(RecallError):
    """A demonstration file that cannot be read or has a malformed fact."""


class ConditionExhausted(RecallError):
    """A demonstration's condition ran out of memory (or stack) proving itself:
    the message names the file:line and the condition."""


@dataclass
class Demonstration:
    name: str
    template: Any      # demonstration(Name, FailedOp, Diagnosis, Conditions, Steps), as read
    source: str
    line: int = 0      # of the fact in `source`
    conditions: tuple[str, ...] = ()   # each condition as written, its variables named


@dataclass
class Shown:
    """A demonstration instantiated for one failure."""

    name: str
    steps: list[Any]
    source: str


def shipped_files() -> list[Path]:
    return sorted(DEMONSTRATIONS_DIR.glob("*.kb"))


class DemonstrationBook:
    """The demonstrations of some files, read into an engine of their own."""

    def __init__(self, paths: list[str | Path]) -> None:
        self.items: list[Demonstration] = []
        for path in paths:
            self.items.extend(read_file(path))

    def __len__(self) -> int:
        return len(self.items)

    def show(self, domain: Domain, failure: State, failed_op: Any, diagnosis: Any,
             expected: State, replaced_types: set[Any] | None = None,
             warnings: list[str] | None = None) -> Shown | None:
        """The first demonstration that recovers from this failure, ground.
        One skipped because a condition ran out of memory is said in
        `warnings` (file:line and the condition)."""
        goal = RecoveryGoal(domain, expected, replaced_types)
        for d in self.items:
            try:
                found = instances(domain, d, failure, failed_op, diagnosis)
            except ConditionExhausted as exc:
                if warnings is not None:
                    warnings.append(str(exc))
                continue
            for steps in found:
                if fits(domain, failure, steps, goal):
                    return Shown(d.name, steps, d.source)
        return None

    def why_none(self, domain: Domain, failure: State, failed_op: Any, diagnosis: Any,
                 expected: State, replaced_types: set[Any] | None = None) -> str:
        """Why show() found no demonstration: none is for this failed
        operation and diagnosis, or, for each that is, its conditions do not
        hold, a step does not apply (the first, and why), or the steps end
        elsewhere than the state the plan expected."""
        goal = RecoveryGoal(domain, expected, replaced_types)
        reasons = []
        for d in self.items:
            if not matches(domain, d, failed_op, diagnosis):
                continue
            try:
                found = instances(domain, d, failure, failed_op, diagnosis)
            except ConditionExhausted as exc:
                reasons.append(str(exc))
                continue
            if not found:
                reasons.append(f"{d.name}: its conditions do not hold in the believed state")
                continue
            run = domain.replay(failure, found[0])
            if not run.ok:
                reasons.append(f"{d.name}: step {run.failed_at + 1} {writeq(run.failed_op)} does not apply "
                               f"({run.check.message})")
            elif not goal.reached(run.state):
                reasons.append(f"{d.name}: its steps apply but do not reach the state the plan expected")
        if not reasons:
            return (f"no demonstration is for {writeq(failed_op)} with {writeq(diagnosis)} "
                    f"({len(self.items)} read)")
        return "no demonstration fits: " + "; ".join(reasons)


def matches(domain: Domain, d: Demonstration, failed_op: Any, diagnosis: Any) -> bool:
    """Whether the demonstration's failed-op and diagnosis templates unify with the failure's."""
    from recall.lang.terms import copy_term

    e = domain.engine
    t = copy_term(d.template)
    mark = len(e.trail)
    try:
        return bool(e.unify(t.args[1], failed_op) and e.unify(t.args[2], diagnosis))
    finally:
        e.undo_to(mark)


def read_file(path: str | Path) -> list[Demonstration]:
    """The demonstration/5 facts of a file; DemonstrationFileError names what
    is wrong. The file is data: it is read, never run -- a directive or a
    rule is refused, and the conditions may name only the kb's predicates
    (its fluents and rules), not builtins that act on the world."""
    from recall.lang.reader import Clause, read_items

    text = read_source(str(path), "demonstration file")
    try:
        items = read_items(text, source=str(path))
    except RecallError as exc:
        raise DemonstrationFileError(str(exc)) from None
    out = []
    for item in items:
        t = deref(item.term) if isinstance(item, Clause) else None
        where = f"{path}:{item.line}"
        if type(t) is not Struct or t.name != "demonstration" or len(t.args) != 5:     # a directive, a rule
            raise DemonstrationFileError(f"{where}: only demonstration/5 facts may stand here "
                                         "(demonstration(Name, FailedOp, Diagnosis, Conditions, Steps)); "
                                         "a demonstration file is read as data, never run")
        name, _fop, _fdg, conds, steps = t.args
        name = deref(name)
        if type(name) is not Atom:
            raise DemonstrationFileError(f"{where}: demonstration name {writeq(name)} is not an atom")
        if to_list(conds) is None or to_list(steps) is None:
            raise DemonstrationFileError(f"{where}: demonstration {name.name}: conditions and steps must be lists")
        for c in to_list(conds) or []:
            c = deref(c)
            if type(c) not in (Atom, Struct):
                raise DemonstrationFileError(f"{where}: demonstration {name.name}: condition {writeq(c)} "
                                             "is not a goal")
        names = {id(v): n for n, v in item.varnames.items()}
        texts = tuple(writeq(resolve(c), var_names=names) for c in to_list(conds) or [])
        out.append(Demonstration(name.name, resolve(t), str(path), item.line, texts))
    if not out:
        raise DemonstrationFileError(f"{path}: no demonstration/5 facts "
                                     "(demonstration(Name, FailedOp, Diagnosis, Conditions, Steps))")
    return out


def instances(domain: Domain, d: Demonstration, failure: State, failed_op: Any, diagnosis: Any) -> list[list[Any]]:
    """Ground step lists of `d` for this failure (one per proof of its conditions)."""
    from recall.lang.terms import copy_term

    e = domain.engine
    t = copy_term(d.template)
    _, fop, fdg, conds, steps = t.args
    mark = len(e.trail)
    out: list[list[Any]] = []
    try:
        if not (e.unify(fop, failed_op) and e.unify(fdg, diagnosis)):
            return []
        fresh = next_fresh(failure.facts)
        goals = []      # (index among the conditions, goal)
        for i, c in enumerate(to_list(conds) or []):
            c = deref(c)
            if type(c) is Struct and c.name == "fresh" and len(c.args) == 1:
                e.unify(c.args[0], Atom(f"{FRESH_PREFIX}{fresh}"))
                fresh += 1
            elif state_query(e, c):
                goals.append((i, c))
            else:
                return []       # a builtin that acts is no condition on the cell: such a demonstration never fits
        conj: Any = Atom("true")
        for i, g in reversed(goals):
            g = _guarded(i, g)
            conj = g if conj == Atom("true") else Struct(",", (g, conj))
        try:
            with e.overlay(failure):
                for _ in e.run(conj):
                    ground = [resolve(s) for s in to_list(steps) or []]
                    if not any(variables_of(s) for s in ground):
                        out.append(ground)
                    if len(out) >= 8:
                        break
        except PrologError as exc:
            raise _exhausted(d, goals, exc) from None
    finally:
        e.undo_to(mark)
    return out


_EXHAUSTED = "$demonstration_condition_exhausted"


def _guarded(i: int, goal: Any) -> Any:
    """catch(Goal, error(resource_error(R), _), throw('$...'(I, R))): the
    condition that ran out of a resource is known by its index."""
    from recall.lang.terms import Var
    r = Var()
    return Struct("catch", (goal, Struct("error", (Struct("resource_error", (r,)), Var())),
                            Struct("throw", (Struct(_EXHAUSTED, (Atom(str(i)), r)),))))


def _exhausted(d: Demonstration, goals: list[tuple[int, Any]], exc: Any) -> Exception:
    """ConditionExhausted for a resource error while proving `d`'s conditions
    (the one that ran out named); any other error as it was."""
    term = deref(exc.term)
    which, resource = None, None
    if type(term) is Struct and term.name == _EXHAUSTED and len(term.args) == 2:
        which, resource = int(deref(term.args[0]).name), deref(term.args[1])
    elif (type(term) is Struct and term.name == "error" and type(deref(term.args[0])) is Struct
          and deref(term.args[0]).name == "resource_error"):
        resource = deref(deref(term.args[0]).args[0])     # outside any one condition (the Python stack)
    if resource is None:
        return exc
    def text(i: int, goal: Any) -> str:
        return d.conditions[i] if i < len(d.conditions) else writeq(goal)
    what = f"condition {text(which, None)}" if which is not None else \
        f"conditions {', '.join(text(i, g) for i, g in goals)}"
    budget = "the memory budget" if resource == Atom("memory") else f"the {writeq(resource)} resource"
    return ConditionExhausted(f"{d.source}:{d.line}: demonstration {d.name}: {what} exhausted {budget}; "
                              "the demonstration is skipped")


# Control and comparison: they only combine or test what the kb's predicates say.
_CONNECTIVES = {("\\+", 1), ("not", 1), (",", 2), (";", 2), ("->", 2)}
_TESTS = {"=", "\\=", "==", "\\==", "<", ">", "=<", ">=", "=:=", "=\\=", "is"}


def state_query(e: Any, c: Any) -> bool:
    """Whether a condition only asks the state and the kb: their predicates,
    combined by negation, conjunction, disjunction and if-then, and tests."""
    c = deref(c)
    if type(c) is Struct and (c.name, len(c.args)) in _CONNECTIVES:
        return all(state_query(e, a) for a in c.args)
    if type(c) is Struct and len(c.args) == 2 and c.name in _TESTS:
        return True
    return e.is_user_predicate(c)


def fits(domain: Domain, state: State, steps: list[Any], goal: RecoveryGoal) -> bool:
    """Every step applies in turn and the last state is the expected one."""
    run = domain.replay(state, steps)
    return run.ok and goal.reached(run.state)
