"""The believed state as frame slots, kept in step with the supervisor's
(kb/operation_frames.kb).

A fact p(X, Y) is the value Y of slot p of frame X; p(X, Y, Z) the value
[Y, Z]; p(X) the value true. Facts whose first argument is not an atom, and
the hidden '$new' facts, have no frame. X is the frame of that name when
the kb has one (scara, gp_1); otherwise the frame is made, an instance of
believed_object. Each change of the believed state is applied as the
difference of the two states: a slot that loses a value and gains one is
replace_value (if_changed), otherwise remove_value (if_removed) and
new_value (if_added). The mirror of what the frames hold is kept per
engine, so that the next supervisor on the same engine (a campaign) goes
on from it.

A demon that throws does not stop the supervisor: the value is stored (or
removed) first, the error is reported through `on_error` with the demon's
frame, slot and kind, and the other changes are applied.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from recall.lang import RecallError, writeq
from recall.lang.frames import frame_store
from recall.lang.terms import Atom, Struct, deref, mklist

OBJECT_CLASS = "believed_object"
Slot = tuple[str, str]                    # (frame, slot)


def slot_of(fact: Any) -> tuple[str, str, Any] | None:
    """(frame, slot, value) of a believed fact, or None when it has no frame."""
    f = deref(fact)
    if type(f) is not Struct or f.name.startswith("$"):
        return None
    first = deref(f.args[0])
    if type(first) is not Atom:
        return None
    rest = f.args[1:]
    value = Atom("true") if not rest else rest[0] if len(rest) == 1 else mklist(list(rest))
    return first.name, f.name, value


def guarded(store: Any, on_error: Callable[[str], None] | None, frame: str, slot: str, kind: str,
            change: Callable[[], Any]) -> None:
    """Make a change of a slot whose demon may throw: the change stands, the
    error is given to `on_error` with the demon's frame, slot and kind (raised
    as a RecallError saying so without one)."""
    try:
        change()
    except RecallError as exc:
        demon = store.demon(frame, slot, kind) or "?"
        msg = f"demon {demon} ({kind} of slot {slot}, frame {frame}) raised an error; the supervisor goes on: {exc}"
        if on_error is None:
            raise RecallError(msg) from None
        on_error(msg)


class BeliefFrames:
    """Keeps the frames of one engine equal to a believed state."""

    def __init__(self, engine: Any, on_error: Callable[[str], None] | None = None) -> None:
        self.store = frame_store(engine)
        self.on_error = on_error
        mirror = getattr(self.store, "belief_mirror", None)
        if mirror is None:
            mirror = self.store.belief_mirror = {}
        self.mirror: dict[Any, tuple[str, str, Any]] = mirror      # fact -> its (frame, slot, value)

    def sync(self, facts: Iterable[Any]) -> None:
        """Make the frames hold `facts` (and no other believed fact)."""
        new = {}
        for f in facts:
            s = slot_of(f)
            if s is not None:
                new[f] = s
        gone = [self.mirror[f] for f in self.mirror if f not in new]
        came = [new[f] for f in new if f not in self.mirror]
        if not gone and not came:
            return
        self.mirror.clear()
        self.mirror.update(new)
        added: dict[Slot, list[Any]] = {}
        for frame, slot, value in came:
            added.setdefault((frame, slot), []).append(value)
        for frame, slot, value in gone:
            if frame not in self.store.frames:
                continue
            fresh = added.get((frame, slot))
            if fresh:
                self._guard(frame, slot, "if_changed",
                            lambda: self.store.replace_value(frame, slot, value, fresh.pop(0)))
            else:
                self._guard(frame, slot, "if_removed", lambda: self.store.remove_value(frame, slot, value))
        for (frame, slot), values in added.items():
            for value in values:
                if frame not in self.store.frames:
                    self.store.new_frame(frame)
                    self.store.new_value(frame, "instance_of", Atom(OBJECT_CLASS))
                self._guard(frame, slot, "if_added", lambda: self.store.new_value(frame, slot, value))

    def _guard(self, frame: str, slot: str, kind: str, change: Callable[[], Any]) -> None:
        guarded(self.store, self.on_error, frame, slot, kind, change)

    def values(self, frame: str, slot: str) -> list[str]:
        return [writeq(v.term) for v in self.store.local_values(frame, slot)]
