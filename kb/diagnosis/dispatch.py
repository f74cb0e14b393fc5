"""Dispatching task operations to the cell, monitored.

A task operation is expanded by the method its operator frame names in
`get_op_expansion` (kb/expansions.kb): under the supervisor, through the
operation's frame, `send(op_K, get_op_expansion, E)` (operation frames,
kb/operation_frames.kb); elsewhere called with the ground operation; each
elementary operation goes to the cell, and its reading to the monitor. After
the last one the believed state is advanced by the operation's effects and
compared with the presence sensors (belief_sensor/2 of monitoring.kb): a
disagreement is a failure too.

The cell is anything with the methods of `sim.protocol.CellProtocol`
(`begin_task`, `execute`, `presence`, `assembled`); kb never imports sim.
Wall time spent inside `cell.execute` is counted apart (`cell_seconds`), so
the supervisor's own cost can be told from the physics.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from recall.kb.cell_data import as_tuple
from recall.kb.diagnosis.monitoring import FailureEvent, Monitor
from recall.kb.planning.planner import Domain, Step
from recall.kb.state import State
from recall.lang import RecallError, writeq
from recall.lang.errors import raise_pending
from recall.lang.terms import Struct, Var, deref, functor_key, resolve, to_list, to_python


class DispatchError(RecallError):
    """A task operation the kb cannot expand into elementary operations."""


@dataclass
class Dispatched:
    """What one task operation did on the cell."""

    op: Any                          # ground task operation
    index: int                       # its dispatch number on the cell (1-based)
    readings: list[Any]
    event: FailureEvent | None       # the failure the monitor saw, or None
    state: State                     # the believed state after it (before it, on a failure)
    sim_seconds: float
    physics_seconds: float


@dataclass
class Dispatcher:
    """Runs task operations on a cell and keeps the believed state."""

    domain: Domain
    monitor: Monitor
    cell: Any
    initial: State                                 # the believed state to start from
    index: int = 0
    ops_executed: int = 0
    cell_seconds: float = 0.0                      # wall time inside cell.execute
    presence: dict[str, Any] = field(default_factory=dict)
    # task op -> its elementary ops; a campaign shares one among its runs
    expansions: dict[Any, list[tuple]] = field(default_factory=dict)
    # called with (task op, the reading's elementary op, the load, the reading) for each reading
    on_reading: Callable[[Any, tuple, str, Any], None] | None = None
    check_belief: bool = True                      # belief against the presence sensors after each op
    # the supervisor's: operations as frames (expanded through send/3) and the believed state as frames
    frames: Any = None                             # kb.supervision.operation_frames.OperationFrames
    beliefs: Any = None                            # kb.supervision.belief_frames.BeliefFrames
    failed_frame: str | None = None                # the frame of the operation that failed last

    def __post_init__(self) -> None:
        if not self.presence:
            self.presence = self.cell.presence()
        self._state = self.initial

    @property
    def state(self) -> State:
        """The believed state (its frames, when kept, follow every change)."""
        return self._state

    @state.setter
    def state(self, state: State) -> None:
        self._state = state
        if self.beliefs is not None:
            self.beliefs.sync(state.facts)

    def expansion(self, op: Any) -> list[tuple]:
        """The elementary operations of `op`, from its operator frame's
        get_op_expansion method."""
        op = deref(op)
        hit = self.expansions.get(op)
        if hit is not None:
            return hit
        key = functor_key(op)
        operator = self.domain.by_key.get(key)
        if operator is None or not operator.expansion:
            raise DispatchError(f"{writeq(op)}: no operator frame with a get_op_expansion method")
        ops = Var()
        found = None
        for _ in self.domain.engine.run(Struct(operator.expansion, (op, ops))):
            found = to_list(resolve(ops))
            break
        if found is None:
            raise DispatchError(f"{writeq(op)}: the method {operator.expansion}/2 of frame "
                                f"{operator.name} gives no expansion")
        out = [as_tuple(to_python(e)) for e in found]
        hit = self.expansions[op] = [e if isinstance(e, tuple) else (e,) for e in out]
        return hit

    def framed_expansion(self, frame: str, op: Any) -> list[tuple]:
        """The elementary operations of an operation frame, by
        send(Frame, get_op_expansion, E): the method its operator frame names."""
        found = self.frames.expansion(frame)
        if found is None:
            raise DispatchError(f"{writeq(op)}: send({frame}, get_op_expansion, E) gives no expansion")
        out = [as_tuple(to_python(e)) for e in found]
        return [e if isinstance(e, tuple) else (e,) for e in out]

    def run(self, step: Step, frame: str | None = None) -> Dispatched:
        """Dispatch one applicable task operation (a Step checked against the
        believed state) and monitor it. With operation frames, `frame` is the
        plan's frame of it (op_K); without one, a recovery's frame is made."""
        op = step.op
        if self.frames is None:
            frame = None
        elif frame is None:
            frame = self.frames.recovery(op, self.failed_frame)
        else:
            self.frames.bind(frame, op)
        elementary = self.expansion(op) if frame is None else self.framed_expansion(frame, op)
        self.index += 1
        self.ops_executed += 1
        label = writeq(op)
        self.cell.begin_task(self.index, label)
        before = self.state
        prev = self.presence
        t_sim = self.cell.t
        load = None
        if frame is not None:
            with self.domain.engine.overlay(before):
                self.frames.set_status(frame, "running")       # the demon of operation_frames.kb sets `load`
            got = self.frames.value(frame, "load")
            load = writeq(got) if got is not None else None
        if load is None:
            load = self.monitor.load(op, before)
        readings: list[Any] = []
        physics = 0.0
        event = None
        for k, e in enumerate(elementary):
            t0 = time.perf_counter()
            r = self.cell.execute(e)
            physics += time.perf_counter() - t0
            raise_pending()                 # a Ctrl-C the cell's physics callbacks swallowed
            readings.append(r)
            if self.on_reading is not None:
                self.on_reading(op, tuple(r.op), load, r)
            event = self.monitor.check(op, r, prev, before, readings, load, last=k == len(elementary) - 1)
            prev = r.presence
            if event is not None:
                break
        self.presence = prev
        self.cell_seconds += physics
        if event is None:
            after = self.domain.apply(before, step)
            devs = self.monitor.check_belief(after, prev) if self.check_belief else []
            if devs:
                event = FailureEvent(op, ("belief",), readings[-1], self.presence, devs, readings)
            else:
                self.state = after
        if frame is not None:
            self.frames.set_status(frame, "failed" if event is not None else "done")
            if event is not None:
                self.failed_frame = frame
        return Dispatched(op, self.index, readings, event, self.state, self.cell.t - t_sim, physics)

    def belief_matches(self) -> bool:
        """The believed state agrees with the presence sensors now."""
        return not self.monitor.check_belief(self.state, self.cell.presence())
