"""Task operations as Golog frames (§2.2; kb/operation_frames.kb).

The most recent plan's operations are the frames op_1 ... op_N, each an
instance of its operator frame, so that it inherits the operator's
get_op_expansion method: the dispatcher expands an operation by
`send(Op, get_op_expansion, Elementary)`. A recovery's operations are
recovery_op_1 ...; a new plan replaces both. The status slot is changed with
replace_value, so if_changed demons see every step of an operation's life
(planned -> running -> done | failed -> recovered).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from recall.kb.supervision.belief_frames import guarded
from recall.lang import writeq
from recall.lang.frames import frame_store
from recall.lang.terms import Atom, Struct, Var, deref, functor_key, mklist, resolve, to_list

PLAN_PREFIX = "op_"
RECOVERY_PREFIX = "recovery_op_"
STATUSES = ("planned", "running", "done", "failed", "recovered")


def operator_frames(domain: Any) -> Callable[[tuple[str, int]], str | None]:
    """(name, arity) of an operation -> the name of its operator frame, in `domain`."""
    def of(key: tuple[str, int]) -> str | None:
        op = domain.by_key.get(key)
        return op.name if op is not None else None
    return of


def _arguments(op: Any) -> Any:
    """An operation's arguments, as a list term."""
    op = deref(op)
    return mklist(list(op.args) if type(op) is Struct else [])


class OperationFrames:
    """The operation frames of one engine (a new plan replaces the last)."""

    def __init__(self, engine: Any, operator_of: Callable[[tuple[str, int]], str | None], on_error: Callable[[str], None] | None = None) -> None:
        self.engine = engine
        self.store = frame_store(engine)
        self.operator_of = operator_of        # (name, arity) -> the operator frame's name, or None
        self.on_error = on_error              # a demon's error, reported; the supervisor goes on
        self.recoveries = 0

    def _clear(self, prefix: str, after: int = 0) -> None:
        """Delete the frames prefix_K, K > after."""
        for name in [n for n in self.store.frames if n.startswith(prefix) and n[len(prefix):].isdigit()
                     and int(n[len(prefix):]) > after]:
            self.store.delete_frame(name)

    def _make(self, name: str, op: Any, index: int, status: str) -> str:
        s = self.store
        s.delete_frame(name)
        s.new_frame(name)
        operator = self.operator_of(functor_key(op))
        slots = ([("instance_of", Atom(operator))] if operator is not None else []) + [
            ("operation", op), ("arguments", _arguments(op)), ("index", index), ("status", Atom(status))]
        for slot, value in slots:
            guarded(s, self.on_error, name, slot, "if_added", lambda: s.new_value(name, slot, value))
        return name

    def plan(self, ops: list[Any], done: int = 0) -> list[str]:
        """op_1 ... op_N for `ops`. A replan keeps the frames of the `done`
        operations run already (their status, failure, recovery) and of the
        recoveries, and replaces the rest."""
        if done == 0:
            self._clear(RECOVERY_PREFIX)
            self.recoveries = 0
        self._clear(PLAN_PREFIX, done)
        return [f"{PLAN_PREFIX}{k}" if k <= done and f"{PLAN_PREFIX}{k}" in self.store.frames
                else self._make(f"{PLAN_PREFIX}{k}", op, k, "done" if k <= done else "planned")
                for k, op in enumerate(ops, 1)]

    def recovery(self, op: Any, of: str | None) -> str:
        """A frame for an operation a recovery runs."""
        self.recoveries += 1
        name = self._make(f"{RECOVERY_PREFIX}{self.recoveries}", op, self.recoveries, "planned")
        if of is not None:
            self.note(name, "recovery_of", Atom(of))
        return name

    def bind(self, name: str, op: Any) -> None:
        """The frame's operation is `op` (a plan's new object may have been
        renamed since the frame was made): its slots follow."""
        if name not in self.store.frames:
            self._make(name, op, int(name.rsplit("_", 1)[1]), "planned")
            return
        old = self.value(name, "operation")
        if old is not None and writeq(old) == writeq(op):
            return
        for slot, value in (("operation", op), ("arguments", _arguments(op))):
            self.note(name, slot, value)

    def status(self, name: str) -> str | None:
        vals = self.store.local_values(name, "status")
        return deref(vals[0].term).name if vals else None

    def set_status(self, name: str, status: str) -> None:
        """Change the status slot: an if_changed demon fires (its error, with
        on_error, is reported and the status stays changed)."""
        old = self.status(name)
        if old == status:
            return
        if old is None:
            guarded(self.store, self.on_error, name, "status", "if_added",
                    lambda: self.store.new_value(name, "status", Atom(status)))
        else:
            guarded(self.store, self.on_error, name, "status", "if_changed",
                    lambda: self.store.replace_value(name, "status", Atom(old), Atom(status)))

    def note(self, name: str, slot: str, value: Any) -> None:
        """Set a one-valued slot (failure, recovery)."""
        if name not in self.store.frames:
            return
        self.store.frames[name].slots.pop(slot, None)
        guarded(self.store, self.on_error, name, slot, "if_added", lambda: self.store.new_value(name, slot, value))

    def value(self, name: str, slot: str) -> Any:
        vals = self.store.local_values(name, slot)
        return resolve(vals[0].term) if vals else None

    def expansion(self, name: str) -> list[Any] | None:
        """send(Name, get_op_expansion, E): the elementary operations, or None."""
        e = Var()
        for _ in self.engine.run(Struct("send", (Atom(name), Atom("get_op_expansion"), e))):
            return to_list(resolve(e))
        return None
