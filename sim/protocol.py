"""The small interface through which kb/repl drive a cell, and its contract.

The supervisor depends on this protocol, not on Pymunk: the simulated
`sim.Cell`, a `sim.replay.ReplayCell` and a future adapter for a real
controller (e.g. over OPC UA) all implement it. `sim.conformance.check_cell`
checks an implementation against the contract below; what it checks is what
kb/ and repl/ assume:

* `t` is the cell clock in seconds: a finite float that never decreases.
* `begin_task(index, label)` announces a task operation (1-based index, its
  text); it returns None and moves no time. Elementary ops that follow belong
  to it (faults and logs are scoped by it).
* `execute(op)` runs one elementary op, given as a tuple ('name', arg, ...),
  a bare name, or a (name, [args]) pair (see `normalize_op`), and returns a
  `sim.readings.Reading` with: `op` the normalised tuple (same name);
  `completed` a bool (False: the controller stopped; the cell still accepts
  ops, e.g. a recovery); `note` a str; `sim_time` == the clock `t` after the
  op and `sim_time - duration` == `t` before it, `duration` >= 0; `ft` 15
  samples of 6 finite floats (Fx Fy Fz Tx Ty Tz, tool frame); `presence`
  equal to `presence()` right after the op.
* An op the cell does not implement, or malformed, or with bad arguments,
  raises `UnknownOperation` (a kb bug, not a cell failure) and leaves the
  clock and the presence sensors as they were; the cell goes on accepting
  ops.
* `presence()` is a JSON-serializable dict whose top-level keys never change
  during a run; it has at least `gripper_holding` (bool), `tool` (str or
  None), `in_position` (bool) and `mates` (component -> bool, the fixture's
  mate sensors). kb/monitoring.kb's sensor_path/2 names the other paths the
  monitor reads (tool_places, feeders, pallet_systems, fixtures, ...).
* `assembled()` is a list of str: exactly the components whose mates read
  True in `presence()`.
* `snapshot()` is JSON-serializable plain data (a dict), for rendering.
* The three sensor reads change nothing: no time passes, nothing moves.
* A cell built the same way (layout, faults, seed) and driven by the same
  calls gives identical readings; a real cell is exempt (check_cell's
  `deterministic=False`).
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from .readings import Reading


class UnknownOperation(ValueError):
    """An elementary operation the cell does not implement (a kb bug)."""


@runtime_checkable
class CellProtocol(Protocol):
    @property
    def t(self) -> float:
        """The cell clock (s): never decreases."""
        ...

    def execute(self, op: Any) -> Reading:
        """Run one elementary operation (a tuple such as ('descend',)) and
        report what the sensors saw; UnknownOperation if the cell cannot."""
        ...

    def begin_task(self, index: int, label: str) -> None:
        """Announce the task operation (1-based) whose elementary ops follow."""
        ...

    def presence(self) -> dict[str, Any]:
        """Current presence-sensor values (plain data, stable top-level keys)."""
        ...

    def snapshot(self) -> dict[str, Any]:
        """Plain-data (JSON-serializable) picture of the cell for rendering."""
        ...

    def assembled(self) -> list[str]:
        """Components that the fixture's mate sensors report in place."""
        ...


def normalize_op(op: Any) -> tuple:
    """Elementary ops arrive as tuples ('name', arg, ...), a bare name, or a
    (name, [args]) pair as produced by term conversion; nested targets alike."""
    if isinstance(op, str):
        return (op,)
    if isinstance(op, list):
        op = tuple(op)
    if isinstance(op, tuple) and len(op) == 2 and isinstance(op[0], str) and isinstance(op[1], list):
        return (op[0], *(normalize_arg(a) for a in op[1]))
    if isinstance(op, tuple) and op and isinstance(op[0], str):
        return (op[0], *(normalize_arg(a) for a in op[1:]))
    raise UnknownOperation(f"not an elementary operation: {op!r}")


def normalize_arg(a: Any) -> Any:
    if isinstance(a, (tuple, list)):
        return normalize_op(a)
    return a
