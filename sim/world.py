"""The cell's world: the Pymunk space, what is in it, the arm's state and the clock.

Everything the motions, the ops and the sensors read or change lives here,
so that they can be separate modules sharing one state (composition, not
inheritance). The world also owns the two sources of randomness that must be
drawn in a fixed order for readings to be reproducible: the seeded `rng`
(sensor noise, fault timing) and the order in which bodies enter the space.

Faults are ground truth: `faults` and `fault_log` never reach the sensors.
"""
from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterable
from typing import Any

import pymunk

from .bodies import (
    CAT_LOAD_DOWN,
    CAT_LOAD_UP,
    CAT_PART,
    CAT_TALL,
    DT,
    GRASP_FRACTION,
    NO_COLLIDE,
    Obj,
    Obstacle,
    Pallet,
    Target,
    Tool,
    shape_filter,
    table_friction,
)
from .faults import Fault, parse_fault, validate
from .kinematics import ScaraKinematics
from .layout import CellLayout, Pose
from .readings import SENSOR_HEIGHT, FTRecorder, G

Wrench = tuple[tuple[float, float, float], tuple[float, float, float]]   # (point, force), world frame


class World:
    """State of one simulated cell and its clock; built from a layout, faults and a seed."""

    def __init__(self, layout: CellLayout, faults: Iterable[Fault | str] = (), seed: int = 0,
                 frame_every: float | None = None):
        self.layout = layout
        self.kin = ScaraKinematics(layout.arm)
        self.faults = [f if isinstance(f, Fault) else parse_fault(f) for f in faults]
        validate(self.faults, layout.tools, layout.feeders, layout.table)
        self.rng = random.Random(seed)
        self.space = pymunk.Space()
        self.space.damping = 0.05
        self.t = 0.0
        self.steps = 0
        self.task_index = 0
        self.task_label = ""
        self.frames: list[dict[str, Any]] = []
        self.frame_every = frame_every
        self.frame_source: Callable[[], dict[str, Any]] | None = None   # the snapshot a frame records
        self._next_frame = 0.0
        self.recorder: FTRecorder | None = None   # the running op's wrench samples
        self.vertical: list[Wrench] = []           # the quill's vertical reaction this step

        self.q: tuple[float, float, float] = self.kin.ik(Pose(layout.arm.l1 * 0.6, layout.arm.l2, 0.0),
                                                         near=(0.0, 0.0, 0.0))
        self.z = layout.arm.z_up
        self.level = "up"
        self.in_position = True      # the last motion reached its goal (the controller's signal)
        self.flange = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.flange.position = self.tip_pose[:2]
        self.flange.angle = self.tip_pose.th
        fl_shape = pymunk.Circle(self.flange, 0.01)
        fl_shape.filter = shape_filter(CAT_LOAD_UP)
        self.space.add(self.flange, fl_shape)
        self.tool: Tool | None = None
        self.held: Obj | None = None
        self.grasp_rel = Pose(0.0, 0.0, 0.0)
        self.grasp_drop = 0.0
        self.target: Target | None = None
        self.fixture_product: dict[str, str | None] = {f: None for f in layout.fixtures}

        # defective faults naming a component bind to the first object seated there
        self._unbound = [f for f in self.faults if f.kind == "defective" and f.target in self.components()]
        self.objects: dict[str, Obj] = {}
        self.tools: dict[str, Tool] = {}
        for name, spec in layout.tools.items():
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            p = layout.tool_places[spec.home]
            body.position, body.angle = (p.x, p.y), p.th
            shape = pymunk.Poly.create_box(body, spec.size)
            shape.filter = NO_COLLIDE
            self.space.add(body, shape)
            self.tools[name] = Tool(name, body, shape, spec.size, spec.grasps)
        self.pallets: dict[str, Pallet] = {}
        for name, spec in layout.pallets.items():
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position, body.angle = (spec.park.x, spec.park.y), spec.park.th
            self.space.add(body)
            self.pallets[name] = Pallet(name, body, spec.size)
            for slot in spec.slots:
                self.spawn(slot.name, slot.part, spec.park.compose(slot.rel), 0.0)
        self.feeder_stock = {f: (0 if any(x.kind == "empty" and x.target == f for x in self.faults) else s.stock)
                             for f, s in layout.feeders.items()}
        self.obstacles: list[Obstacle] = []
        tall_from = layout.arm.z_up - max(GRASP_FRACTION * p.shape.height for p in layout.parts.values())
        self._tall_from = tall_from
        for f in self.faults:
            if f.kind == "obstacle":
                self.add_obstacle(f.x, f.y, f.size, f.height)
        self.slip_done: set[int] = set()        # task ops whose slip fault has acted
        self.collision_done: set[int] = set()   # task ops whose collision fault has acted
        self.fault_log: list[tuple[int, str]] = []   # (task index, fault spec): a fault acted (ground truth)

    # --- populating the space ----------------------------------------------------
    def components(self) -> set[str]:
        """Every component name of every product."""
        return {c for mates in self.layout.products.values() for c in mates}

    def bind_flaws(self, o: Obj, comp: str) -> None:
        """`o` becomes `comp`: faults written against the component are its own now."""
        for f in [f for f in self._unbound if f.target == comp]:
            o.flaws = o.flaws | {f.seat or "*"}
            self._unbound.remove(f)

    def spawn(self, name: str, part: str, pose: Pose, z: float) -> Obj:
        """A new part `name` resting (kinematic) at `pose`, with the flaws faults give it."""
        ptype = self.layout.parts[part]
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position, body.angle = (pose.x, pose.y), pose.th
        sh = ptype.shape
        shape: pymunk.Shape
        if sh.kind == "circle":
            shape = pymunk.Circle(body, sh.dims[0])
        else:
            shape = pymunk.Poly.create_box(body, sh.dims[:2])
        shape.filter = shape_filter(CAT_PART)
        shape.friction = 0.6
        self.space.add(body, shape)
        flaws: set[str] = set()
        for f in self.faults:
            if f.kind == "defective" and f.target == name and f not in self._unbound:
                flaws.add(f.seat or "*")
        obj = Obj(name, ptype, body, [shape], z, frozenset(flaws))
        self.objects[name] = obj
        return obj

    def add_obstacle(self, x: float, y: float, size: float, height: float,
                     transient: bool = False) -> Obstacle:
        """A dynamic box on the table; tall ones meet the raised load, low ones only a descent."""
        tall = height > self._tall_from
        mass = 5.0
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (size, size)))
        body.position = (x, y)
        body.velocity_func = table_friction
        shape = pymunk.Poly.create_box(body, (size, size))
        shape.filter = shape_filter(CAT_TALL) if tall else shape_filter(CAT_PART)
        shape.friction = 0.6
        self.space.add(body, shape)
        ob = Obstacle(body, shape, size, height, transient)
        self.obstacles.append(ob)
        return ob

    def withdraw_intruders(self) -> None:
        """Whatever entered the arm's path has left by the next operation."""
        for ob in [ob for ob in self.obstacles if ob.transient]:
            self.space.remove(ob.body, ob.shape)
            self.obstacles.remove(ob)

    def take_away(self, o: Obj) -> None:
        """`o` leaves the cell (a person removed it)."""
        self.space.remove(o.body, *o.shapes)
        del self.objects[o.name]

    # --- the arm's load ------------------------------------------------------------
    @property
    def tip_pose(self) -> Pose:
        return self.kin.fk(self.q)

    def load_bodies(self) -> list[pymunk.Body]:
        """The bodies that move with the arm: flange, mounted tool, held part."""
        bodies = [self.flange]
        if self.tool:
            bodies.append(self.tool.body)
        if self.held:
            bodies.append(self.held.body)
        return bodies

    def set_level(self, level: str) -> None:
        """The quill's level decides what the load can collide with."""
        self.level = level
        f = shape_filter(CAT_LOAD_UP if level == "up" else CAT_LOAD_DOWN)
        for b in self.load_bodies():
            for s in b.shapes:
                s.filter = f

    @staticmethod
    def drive(body: pymunk.Body, pose: Pose) -> None:
        """Velocities that bring a kinematic body to `pose` in one step."""
        body.velocity = ((pose.x - body.position.x) / DT, (pose.y - body.position.y) / DT)
        body.angular_velocity = math.remainder(pose.th - body.angle, 2 * math.pi) / DT

    def drive_arm(self, tip: Pose) -> None:
        self.drive(self.flange, tip)
        if self.tool:
            self.drive(self.tool.body, tip)
        if self.held:
            self.drive(self.held.body, tip.compose(self.grasp_rel))

    # --- the clock -------------------------------------------------------------
    def step(self, tip: Pose | None = None, extra: Callable[[], None] | None = None) -> tuple[float, float]:
        """Advance one step, sampling the wrist F/T sensor and recording a frame
        when due; returns the planar contact force on the gripper."""
        self.drive_arm(tip if tip is not None else self.tip_pose)
        if extra:
            extra()
        self.space.step(DT)
        self.t += DT
        self.steps += 1
        fx = fy = 0.0
        forces: list[Wrench] = []
        zc = self.z - self.grasp_drop / 2 if self.held else self.z
        for b in self.load_bodies():
            for arb in self.arbiters(b):
                j, p = arb
                f = (j[0] / DT, j[1] / DT, 0.0)
                fx += f[0]
                fy += f[1]
                forces.append(((p[0], p[1], zc), f))
        tp = self.tip_pose
        if self.held:
            c = self.held.pose
            m = self.held.part.mass
            forces.append(((c.x, c.y, self.z - self.grasp_drop + self.held.part.shape.height / 2),
                           (0.0, 0.0, -m * G)))
        forces.extend(self.vertical)
        if self.recorder is not None:
            self.recorder.add((tp.x, tp.y, self.z + SENSOR_HEIGHT), tp.th, forces)
        if self.frame_every is not None and self.t >= self._next_frame:
            assert self.frame_source is not None, "a world recording frames needs a frame_source"
            self.frames.append(self.frame_source())
            self._next_frame = self.t + self.frame_every
        for b in self.load_bodies():
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        return fx, fy

    @staticmethod
    def arbiters(body: pymunk.Body) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """(impulse on `body`, contact point) of each of its contacts this step."""
        out: list[tuple[tuple[float, float], tuple[float, float]]] = []

        def visit(arb: pymunk.Arbiter) -> None:
            j = arb.total_impulse
            pts = arb.contact_point_set.points
            if pts:
                px = sum(p.point_a.x for p in pts) / len(pts)
                py = sum(p.point_a.y for p in pts) / len(pts)
            else:
                px, py = body.position
            # total_impulse is the impulse on the arbiter's first shape's body;
            # each_arbiter presents `body` first, so this is the force on it.
            out.append(((j.x, j.y), (px, py)))

        body.each_arbiter(visit)
        return out

    def wait(self, seconds: float) -> None:
        """Let time pass (at least one step) with the arm still."""
        for _ in range(max(1, round(seconds / DT))):
            self.step()

    # --- faults tied to a task operation ------------------------------------------
    def fired(self, faults: Iterable[Fault]) -> None:
        """Note, as ground truth for scoring, that these faults acted in the running task operation."""
        for f in faults:
            entry = (self.task_index, f.spec())
            if entry not in self.fault_log:
                self.fault_log.append(entry)

    def obstacle_faults(self, x: float, y: float, within: float = 0.06) -> list[Fault]:
        return [f for f in self.faults if f.kind == "obstacle" and math.hypot(f.x - x, f.y - y) <= within]

    def armed(self, kind: str, done: set[int]) -> Fault | None:
        """The fault of this kind tied to the running task operation, once."""
        if self.task_index in done:
            return None
        return next((f for f in self.faults if f.kind == kind and f.op == self.task_index), None)
