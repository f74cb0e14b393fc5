"""The Cranfield cell in Pymunk: the `Cell` that implements `sim.protocol.CellProtocol`.

Top view. The table plane is Pymunk's plane; heights are kept per object
(bottom z and height), so the cell is 2.5-D:

* The quill's vertical axis has discrete levels: ``up`` (transfer height),
  ``down`` (at a pick/place height) and ``pressing`` (inserting). Levels map
  to collision categories: a raised gripper and its load only collide with
  tall foreign objects; parts and low obstacles matter only when descending,
  where the cell checks the load's footprint against what lies beneath.
* The gripper, the mounted tool and a held part are kinematic bodies driven
  along the arm's forward-kinematics path, so contacts with dynamic bodies
  (an obstacle, a loose part) produce the impulses the F/T sensor reports.
* Parts resting in feeders, pallets and the fixture are kinematic (they do not
  drift); a part that slips falls to the table as a dynamic body and slides.

Faults are ground truth inside the cell; the sensors are all that leave it.

The cell is composed of modules of one job each, sharing one `World`:

* `sim.world`   -- the space, its bodies and spawning, the arm's state, the clock;
* `sim.targets` -- move specs resolved into poses, seats, occupants, free areas;
* `sim.motion`  -- transfers (slips, collisions), the quill, sliding parts, conveyors;
* `sim.ops`     -- the elementary ops (`op_*`), their preconditions and stops;
* `sim.sensors` -- presence, mate sensors, the rendering snapshot;
* `sim.bodies`  -- the records and constants they share.

`Cell` wires them together and adds what the protocol asks of a whole cell:
`execute` turns an op into a `Reading`.
"""
from __future__ import annotations

import inspect
from collections.abc import Iterable
from typing import Any

from .bodies import DT, Obj, Stop, Target, Tool
from .faults import Fault
from .geometry import footprints_overlap
from .layout import CellLayout, Pose
from .motion import Motion
from .ops import ElementaryOps
from .protocol import UnknownOperation, normalize_arg, normalize_op
from .readings import FTRecorder, Reading, op_text
from .sensors import Sensors
from .targets import Targets
from .world import World

_Stop = Stop   # the name this module gave it before the split

__all__ = ["DT", "Cell", "Obj", "Target", "UnknownOperation", "footprints_overlap", "normalize_arg",
           "normalize_op"]


class Cell:
    """The simulated cell; implements `sim.protocol.CellProtocol`.

    `world`, `targets`, `motion`, `ops` and `sensors` are its parts; the
    properties below are the state tests and tools read (the ground truth
    among them, `fault_log`, is for scoring only)."""

    def __init__(self, layout: CellLayout, faults: Iterable[Fault | str] = (), seed: int = 0,
                 frame_every: float | None = None):
        self.world = World(layout, faults, seed, frame_every)
        self.targets = Targets(self.world)
        self.motion = Motion(self.world, self.targets)
        self.ops = ElementaryOps(self.world, self.targets, self.motion)
        self.sensors = Sensors(self.world, self.targets)
        self.world.frame_source = self.sensors.snapshot

    # --- the protocol ------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.world.t

    def begin_task(self, index: int, label: str) -> None:
        """Tell the cell which task operation (1-based) runs next."""
        self.world.task_index = index
        self.world.task_label = label

    def execute(self, op: Any) -> Reading:
        """Run one elementary operation and report what the sensors saw."""
        w = self.world
        op = normalize_op(op)
        handler = self.ops.handlers.get(op[0])
        if handler is None:
            raise UnknownOperation(f"unknown elementary operation {op_text(op)!r}; "
                                   f"known: {', '.join(sorted(self.ops.handlers))}")
        try:
            inspect.signature(handler).bind(*op[1:])
        except TypeError as e:
            raise UnknownOperation(f"bad arguments for {op_text(op)!r}: {e}") from None
        w.withdraw_intruders()
        t0 = w.t
        w.recorder = FTRecorder(w.rng)
        try:
            result = handler(*op[1:])
        except TypeError as e:   # an argument of the wrong type, e.g. move_to(None, 0)
            raise UnknownOperation(f"bad arguments for {op_text(op)!r}: {e}") from None
        note = result.note if isinstance(result, Stop) else (result or "")
        completed = not isinstance(result, Stop)
        if w.steps == 0 or w.t == t0:
            w.step()
        trace = w.recorder.trace()
        w.recorder = None
        w.vertical = []
        return Reading(op, completed, w.t, w.t - t0, trace, self.presence(), note)

    def presence(self) -> dict[str, Any]:
        """Presence sensors: what a supervisor can see without ground truth."""
        return self.sensors.presence()

    def mates_occupied(self) -> dict[str, bool]:
        """The fixture's mate sensors, by component."""
        return self.sensors.mates_occupied()

    def assembled(self) -> list[str]:
        return self.sensors.assembled()

    def snapshot(self) -> dict[str, Any]:
        """Plain-data picture of the cell, for rendering."""
        return self.sensors.snapshot()

    # --- state read by tests, rendering and scoring --------------------------------
    @property
    def layout(self) -> CellLayout:
        return self.world.layout

    @property
    def steps(self) -> int:
        """Physics steps taken so far."""
        return self.world.steps

    @property
    def frames(self) -> list[dict[str, Any]]:
        """Snapshots taken every `frame_every` s of cell time (for an animation)."""
        return self.world.frames

    @property
    def objects(self) -> dict[str, Obj]:
        return self.world.objects

    @property
    def held(self) -> Obj | None:
        return self.world.held

    @property
    def tool(self) -> Tool | None:
        return self.world.tool

    @property
    def tip_pose(self) -> Pose:
        return self.world.tip_pose

    @property
    def faults(self) -> list[Fault]:
        """The faults still in force (ground truth; maintenance clears some)."""
        return self.world.faults

    @property
    def fault_log(self) -> list[tuple[int, str]]:
        """(task index, fault spec) of each fault that acted (ground truth, for scoring)."""
        return self.world.fault_log
