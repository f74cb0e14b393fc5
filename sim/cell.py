"""The Cranfield cell in Pymunk: bodies, elementary operations, sensors, faults.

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
"""
from __future__ import annotations

import math
import random
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import pymunk

from .faults import SELF, Fault, parse_fault, validate
from .kinematics import ScaraKinematics, Unreachable
from .layout import CellLayout, MateSpec, PartShape, PartType, Pose
from .readings import SENSOR_HEIGHT, Z_STIFFNESS, FTRecorder, G, Reading, op_text

DT = 1.0 / 200.0
CAT_LOAD_UP = 0b0001    # gripper, tool and load at the transfer level
CAT_LOAD_DOWN = 0b0010  # the same, lowered
CAT_PART = 0b0100       # parts lying on the table, in pallets, feeders, fixture
CAT_TALL = 0b1000       # foreign objects taller than the transfer clearance
XY_STOP_FORCE = 25.0    # N: protective stop on planar contact force
Z_STOP_FORCE = 30.0     # N: the quill stops pressing beyond this
SEAT_FORCE = 12.0       # N: press force that confirms a part is home
PRESS_SPEED = 0.02      # m/s
GRIP_TIME = 0.3
SETTLE_TIME = 0.06
CONVEYOR_SPEED = 0.25   # m/s
FEED_TIME = 1.0
POS_TOL = 0.002         # m: presence sensors' position tolerance
ANG_TOL = 0.05          # rad
GRASP_FRACTION = 0.6    # fingertips close this far up a part's height
TOOL_SEAT_Z = 0.02      # fingertip height when a tool sits in its place
FLAW_SPREAD = 0.0015    # m: a flaw lies within this radius of its seat's contact point
TABLE_FRICTION = 4.0    # m/s^2: deceleration of a part sliding on the table (mu g)
MAINTENANCE_TIME = 5.0  # s: clearing a chute, refilling a feeder, replacing a gripper


class UnknownOperation(ValueError):
    """An elementary operation the cell does not implement (a kb bug)."""


@dataclass
class Obj:
    """A part in the cell; `z` is its bottom height."""

    name: str
    part: PartType
    body: pymunk.Body
    shapes: list[pymunk.Shape]
    z: float
    flaws: frozenset[str] = frozenset()   # ground truth: seats that are flawed ("*" = all, SELF = itself)
    in_chute: str | None = None           # feeder whose chute holds it (jam)

    @property
    def pose(self) -> Pose:
        return Pose(self.body.position.x, self.body.position.y, self.body.angle)

    @property
    def top(self) -> float:
        return self.z + self.part.shape.height


@dataclass
class Tool:
    name: str
    body: pymunk.Body
    shape: pymunk.Shape
    size: tuple[float, float]
    grasps: frozenset[str]


@dataclass
class Obstacle:
    body: pymunk.Body
    shape: pymunk.Shape
    size: float
    height: float
    transient: bool = False   # an intruder that withdraws after the arm stops


@dataclass
class Pallet:
    name: str
    body: pymunk.Body
    size: tuple[float, float]
    at: str | None = None   # pallet system presenting it, or None when parked


@dataclass
class Target:
    kind: str
    args: tuple
    pose: Pose                        # where the load (or the fingers) goes
    mate: MateSpec | None = None
    fixture_pose: Pose | None = None
    product: str | None = None


@dataclass
class _Stop:
    """Why a motion ended early."""

    note: str


def _filter(cat: int) -> pymunk.ShapeFilter:
    # Tall foreign objects do not collide with parts: one dropped onto a
    # pallet must stay where it was put, not be ejected by the stock beneath.
    masks = {CAT_LOAD_UP: CAT_TALL, CAT_LOAD_DOWN: CAT_TALL | CAT_PART,
             CAT_PART: CAT_LOAD_DOWN, CAT_TALL: CAT_LOAD_UP | CAT_LOAD_DOWN | CAT_TALL}
    return pymunk.ShapeFilter(categories=cat, mask=masks[cat])


QUERY_FILTER = pymunk.ShapeFilter(categories=CAT_LOAD_DOWN, mask=CAT_PART | CAT_TALL)
NO_COLLIDE = pymunk.ShapeFilter(categories=0, mask=0)


def _table_friction(body: pymunk.Body, gravity: tuple[float, float], damping: float, dt: float) -> None:
    """Coulomb friction of a body sliding on the table."""
    pymunk.Body.update_velocity(body, gravity, damping, dt)
    v = body.velocity
    speed = v.length
    if speed > 0:
        body.velocity = v * max(0.0, 1.0 - TABLE_FRICTION * dt / speed)
    body.angular_velocity *= max(0.0, 1.0 - 20.0 * dt)


def _angle_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 2 * math.pi))


class Cell:
    """The simulated cell; implements `sim.protocol.CellProtocol`."""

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
        self._next_frame = 0.0
        self._recorder: FTRecorder | None = None
        self._vertical: list[tuple[tuple[float, float, float], tuple[float, float, float]]] = []

        self.q: tuple[float, float, float] = self.kin.ik(Pose(layout.arm.l1 * 0.6, layout.arm.l2, 0.0),
                                                         near=(0.0, 0.0, 0.0))
        self.z = layout.arm.z_up
        self.level = "up"
        self.in_position = True      # the last motion reached its goal (the controller's signal)
        self.flange = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        self.flange.position = self.tip_pose[:2]
        self.flange.angle = self.tip_pose.th
        fl_shape = pymunk.Circle(self.flange, 0.01)
        fl_shape.filter = _filter(CAT_LOAD_UP)
        self.space.add(self.flange, fl_shape)
        self.tool: Tool | None = None
        self.held: Obj | None = None
        self.grasp_rel = Pose(0.0, 0.0, 0.0)
        self.grasp_drop = 0.0
        self.target: Target | None = None
        self.fixture_product: dict[str, str | None] = {f: None for f in layout.fixtures}

        # defective faults naming a component bind to the first object seated there
        self._unbound = [f for f in self.faults if f.kind == "defective" and f.target in self._components()]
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
                self._spawn(slot.name, slot.part, spec.park.compose(slot.rel), 0.0)
        self.feeder_stock = {f: (0 if any(x.kind == "empty" and x.target == f for x in self.faults) else s.stock)
                             for f, s in layout.feeders.items()}
        self.obstacles: list[Obstacle] = []
        tall_from = layout.arm.z_up - max(GRASP_FRACTION * p.shape.height for p in layout.parts.values())
        self._tall_from = tall_from
        for f in self.faults:
            if f.kind == "obstacle":
                self._add_obstacle(f.x, f.y, f.size, f.height)
        self._slip_done: set[int] = set()
        self._collision_done: set[int] = set()
        self.fault_log: list[tuple[int, str]] = []   # (task index, fault spec): a fault acted (ground truth)

    # --- construction helpers ------------------------------------------------
    def _components(self) -> set[str]:
        return {c for mates in self.layout.products.values() for c in mates}

    def _bind_flaws(self, o: Obj, comp: str) -> None:
        """`o` becomes `comp`: faults written against the component are its own now."""
        for f in [f for f in self._unbound if f.target == comp]:
            o.flaws = o.flaws | {f.seat or "*"}
            self._unbound.remove(f)

    def _spawn(self, name: str, part: str, pose: Pose, z: float) -> Obj:
        ptype = self.layout.parts[part]
        body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
        body.position, body.angle = (pose.x, pose.y), pose.th
        sh = ptype.shape
        shape: pymunk.Shape
        if sh.kind == "circle":
            shape = pymunk.Circle(body, sh.dims[0])
        else:
            shape = pymunk.Poly.create_box(body, sh.dims[:2])
        shape.filter = _filter(CAT_PART)
        shape.friction = 0.6
        self.space.add(body, shape)
        flaws: set[str] = set()
        for f in self.faults:
            if f.kind == "defective" and f.target == name and f not in self._unbound:
                flaws.add(f.seat or "*")
        obj = Obj(name, ptype, body, [shape], z, frozenset(flaws))
        self.objects[name] = obj
        return obj

    def _add_obstacle(self, x: float, y: float, size: float, height: float,
                      transient: bool = False) -> Obstacle:
        tall = height > self._tall_from
        mass = 5.0
        body = pymunk.Body(mass, pymunk.moment_for_box(mass, (size, size)))
        body.position = (x, y)
        body.velocity_func = _table_friction
        shape = pymunk.Poly.create_box(body, (size, size))
        shape.filter = _filter(CAT_TALL) if tall else _filter(CAT_PART)
        shape.friction = 0.6
        self.space.add(body, shape)
        ob = Obstacle(body, shape, size, height, transient)
        self.obstacles.append(ob)
        return ob

    # --- geometry of the arm -------------------------------------------------
    @property
    def tip_pose(self) -> Pose:
        return self.kin.fk(self.q)

    def _load_bodies(self) -> list[pymunk.Body]:
        bodies = [self.flange]
        if self.tool:
            bodies.append(self.tool.body)
        if self.held:
            bodies.append(self.held.body)
        return bodies

    def _set_level(self, level: str) -> None:
        self.level = level
        f = _filter(CAT_LOAD_UP if level == "up" else CAT_LOAD_DOWN)
        for b in self._load_bodies():
            for s in b.shapes:
                s.filter = f

    @staticmethod
    def _drive(body: pymunk.Body, pose: Pose) -> None:
        """Velocities that bring a kinematic body to `pose` in one step."""
        body.velocity = ((pose.x - body.position.x) / DT, (pose.y - body.position.y) / DT)
        body.angular_velocity = math.remainder(pose.th - body.angle, 2 * math.pi) / DT

    def _drive_arm(self, tip: Pose) -> None:
        self._drive(self.flange, tip)
        if self.tool:
            self._drive(self.tool.body, tip)
        if self.held:
            self._drive(self.held.body, tip.compose(self.grasp_rel))

    # --- the clock -------------------------------------------------------------
    def _step(self, tip: Pose | None = None, extra: Callable[[], None] | None = None) -> tuple[float, float]:
        """Advance one step; returns the planar contact force on the gripper."""
        self._drive_arm(tip if tip is not None else self.tip_pose)
        if extra:
            extra()
        self.space.step(DT)
        self.t += DT
        self.steps += 1
        fx = fy = 0.0
        forces: list[tuple[tuple[float, float, float], tuple[float, float, float]]] = []
        zc = self.z - self.grasp_drop / 2 if self.held else self.z
        for b in self._load_bodies():
            for arb in self._arbiters(b):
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
        forces.extend(self._vertical)
        if self._recorder is not None:
            self._recorder.add((tp.x, tp.y, self.z + SENSOR_HEIGHT), tp.th, forces)
        if self.frame_every is not None and self.t >= self._next_frame:
            self.frames.append(self.snapshot())
            self._next_frame = self.t + self.frame_every
        for b in self._load_bodies():
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
        return fx, fy

    @staticmethod
    def _arbiters(body: pymunk.Body) -> list[tuple[tuple[float, float], tuple[float, float]]]:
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

    def _wait(self, seconds: float) -> None:
        for _ in range(max(1, round(seconds / DT))):
            self._step()

    # --- task scoping (faults tied to a task operation) ----------------------
    def begin_task(self, index: int, label: str) -> None:
        """Tell the cell which task operation (1-based) runs next."""
        self.task_index = index
        self.task_label = label

    def _fired(self, faults: Iterable[Fault]) -> None:
        """Note, as ground truth for scoring, that these faults acted in the running task operation."""
        for f in faults:
            entry = (self.task_index, f.spec())
            if entry not in self.fault_log:
                self.fault_log.append(entry)

    def _obstacle_faults(self, x: float, y: float, within: float = 0.06) -> list[Fault]:
        return [f for f in self.faults if f.kind == "obstacle" and math.hypot(f.x - x, f.y - y) <= within]

    def _armed(self, kind: str, done: set[int]) -> Fault | None:
        """The fault of this kind tied to the running task operation, once."""
        if self.task_index in done:
            return None
        return next((f for f in self.faults if f.kind == kind and f.op == self.task_index), None)

    # --- the protocol ------------------------------------------------------------
    def execute(self, op: Any) -> Reading:
        """Run one elementary operation and report what the sensors saw."""
        op = normalize_op(op)
        handler = self._handlers().get(op[0])
        if handler is None:
            raise UnknownOperation(f"unknown elementary operation {op_text(op)!r}; "
                                   f"known: {', '.join(sorted(self._handlers()))}")
        self._withdraw_intruders()
        t0 = self.t
        self._recorder = FTRecorder(self.rng)
        try:
            result = handler(*op[1:])
        except TypeError as e:
            raise UnknownOperation(f"bad arguments for {op_text(op)!r}: {e}") from None
        note = result.note if isinstance(result, _Stop) else (result or "")
        completed = not isinstance(result, _Stop)
        if self.steps == 0 or self.t == t0:
            self._step()
        trace = self._recorder.trace()
        self._recorder = None
        self._vertical = []
        return Reading(op, completed, self.t, self.t - t0, trace, self.presence(), note)

    def _handlers(self) -> dict[str, Callable[..., Any]]:
        return {"move_above": self.op_move_above, "move_to": self.op_move_to, "descend": self.op_descend,
                "ascend": self.op_ascend, "press": self.op_press, "grip": self.op_grip,
                "release": self.op_release, "attach_tool": self.op_attach_tool,
                "detach_tool": self.op_detach_tool, "feed": self.op_feed, "pallet_in": self.op_pallet_in,
                "pallet_out": self.op_pallet_out, "set_fixture": self.op_set_fixture,
                "clear_jam": self.op_clear_jam, "refill": self.op_refill, "repair_tool": self.op_repair_tool,
                "remove_foreign_object": self.op_remove_foreign_object}

    # --- targets -------------------------------------------------------------------
    def _resolve(self, spec: tuple) -> Target | _Stop:
        kind, args = spec[0], tuple(spec[1:])
        L = self.layout
        if kind == "mate":
            prod, comp = args
            mates = L.products.get(prod)
            if not mates or comp not in mates:
                return _Stop(f"no mate pose {comp} for product {prod}")
            fix = next((f for f, p in self.fixture_product.items() if p == prod), None)
            if fix is None:
                return _Stop(f"no fixture is set for {prod}")
            fpose = L.fixtures[fix].pose
            m = mates[comp]
            return Target(kind, args, fpose.compose(m.rel), m, fpose, prod)
        if kind == "tool_place":
            (tp,) = args
            if tp not in L.tool_places:
                return _Stop(f"no tool place {tp}")
            return Target(kind, args, L.tool_places[tp])
        if kind == "feeder":
            (fd,) = args
            if fd not in L.feeders:
                return _Stop(f"no feeder {fd}")
            return Target(kind, args, L.feeders[fd].pose)
        if kind in ("pallet_stock", "pallet_place"):
            pal, obj = args
            if pal not in self.pallets:
                return _Stop(f"no pallet {pal}")
            p = self.pallets[pal]
            if p.at is None:
                return _Stop(f"pallet {pal} is not presented")
            ppose = Pose(p.body.position.x, p.body.position.y, p.body.angle)
            slots = [(s, ppose.compose(s.rel)) for s in L.pallets[pal].slots]
            if kind == "pallet_stock":
                o = self.objects.get(obj)
                if o is not None and o is not self.held:
                    for s, sp in slots:
                        if self._at(o.pose, sp):
                            return Target(kind, args, sp)
                    if self._on_pallet(o, ppose, p.size):
                        return Target(kind, args, o.pose)      # put there off its stock slots
                for s, sp in slots:
                    if s.name == obj:
                        return Target(kind, args, sp)
                return _Stop(f"{obj} has no place in pallet {pal}")
            part = self.held.part.name if self.held else (self.objects[obj].part.name if obj in self.objects else "")
            free = [(s, sp) for s, sp in slots if s.part == part and self._occupant(sp) is None]
            free.sort(key=lambda x: x[0].name != obj)
            if free:
                return Target(kind, args, free[0][1])
            spot = self._free_area(ppose, p.size)
            if spot is None:
                return _Stop(f"no free {part} slot nor room in pallet {pal}")
            return Target(kind, args, spot)
        if kind == "table_spot":
            (obj,) = args
            if self.held is None and obj in self.objects:
                return Target(kind, args, self.objects[obj].pose)
            for name, (x, y) in sorted(L.table_spots.items()):
                pose = Pose(x, y, 0.0)
                if self._footprint_clear(pose):
                    return Target(kind, args, pose)
            return _Stop("no free table spot")
        if kind == "object":
            (obj,) = args
            o = self.objects.get(obj)
            if o is None or o is self.held:
                return _Stop(f"no object {obj} to go to")
            return Target(kind, args, o.pose)
        if kind == "pose":
            x, y, th = (float(a) for a in args)
            return Target(kind, args, Pose(x, y, th))
        raise UnknownOperation(f"unknown move target {op_text(spec)!r}")

    def _at(self, a: Pose, b: Pose, tol: float = POS_TOL) -> bool:
        return math.hypot(a.x - b.x, a.y - b.y) <= tol and self._ang_ok(a, b)

    def _ang_ok(self, a: Pose, b: Pose) -> bool:
        # symmetric shapes: boxes look the same turned by pi, circles always
        d = _angle_diff(a.th, b.th)
        return d <= ANG_TOL or abs(d - math.pi) <= ANG_TOL

    def _occupant(self, pose: Pose, tol: float = 0.005,
                  where: list[tuple[Obj, float, float]] | None = None) -> Obj | None:
        for o, x, y in where if where is not None else self._positions():
            if abs(x - pose.x) <= tol and abs(y - pose.y) <= tol and math.hypot(x - pose.x, y - pose.y) <= tol:
                return o
        return None

    def _positions(self) -> list[tuple[Obj, float, float]]:
        """(object, x, y) of every object not held, read once."""
        out = []
        for o in self.objects.values():
            if o is not self.held:
                p = o.body.position
                out.append((o, p.x, p.y))
        return out

    def _free_area(self, pallet: Pose, size: tuple[float, float], step: float = 0.005) -> Pose | None:
        """A pose on the pallet, off its stock slots, where the held part fits
        wholly on the pallet and touches nothing: the first of a grid, both
        orientations, nearest the pallet's centre first."""
        if self.held is None:
            return None
        sh = self.held.part.shape
        w, h = (sh.dims[0] * 2, sh.dims[0] * 2) if sh.kind == "circle" else (sh.dims[0], sh.dims[1])
        cands = []
        for th, (ex, ey) in ((0.0, (w, h)), (math.pi / 2, (h, w))):
            nx = int((size[0] - ex) / 2 / step)
            ny = int((size[1] - ey) / 2 / step)
            if nx < 0 or ny < 0:
                continue
            for i in range(-nx, nx + 1):
                for j in range(-ny, ny + 1):
                    cands.append((math.hypot(i, j), i * step, j * step, th))
        cands.sort()
        others = [(o.pose, o.part.shape) for o in self.objects.values() if o is not self.held and not o.in_chute]
        for _, dx, dy, th in cands:
            pose = pallet.compose(Pose(dx, dy, th))
            if not any(footprints_overlap(pose, sh, p, s) for p, s in others) and \
                    not any(footprints_overlap(pose, sh, Pose(*ob.body.position, ob.body.angle), _box(ob.size))
                            for ob in self.obstacles):
                return pose
        return None

    def _footprint_clear(self, pose: Pose) -> bool:
        """Would the held load fit at `pose` on the table?"""
        r = self.held.part.shape.half_extent() if self.held else 0.01
        for o in self.objects.values():
            if o is self.held:
                continue
            if math.hypot(o.pose.x - pose.x, o.pose.y - pose.y) < r + o.part.shape.half_extent():
                return False
        return True

    # --- motions -------------------------------------------------------------
    def op_move_above(self, spec: Any) -> str | _Stop:
        spec = normalize_op(spec)
        tgt = self._resolve(spec)
        if isinstance(tgt, _Stop):
            self.target = None
            return tgt
        tip = tgt.pose.compose(self.grasp_rel.inverse()) if self.held else tgt.pose
        res = self._move(tip)
        self.target = tgt if not isinstance(res, _Stop) else None
        return res

    def op_move_to(self, x: float, y: float, th: float = 0.0) -> str | _Stop:
        self.target = None
        return self._move(Pose(float(x), float(y), float(th)))

    def _move(self, tip: Pose) -> str | _Stop:
        if self.level != "up":
            self.in_position = False
            return _Stop(f"interlock: transfer requested at level {self.level}")
        try:
            q1 = self.kin.ik(tip, near=self.q)
        except Unreachable as e:
            self.in_position = False
            return _Stop(f"unreachable: {e}")
        q0 = self.q
        dq = [b - a for a, b in zip(q0, q1)]
        T = max(0.2, 1.5 * max(abs(d) / v for d, v in zip(dq, self.layout.arm.speeds)))
        n = max(1, math.ceil(T / DT))
        holding = self.held is not None
        slip_at = None
        slipped: Obj | None = None
        fault = self._armed("slip", self._slip_done) if holding else None
        if fault is not None:
            self._slip_done.add(self.task_index)
            slip_at = fault.at if fault.at is not None else self.rng.uniform(0.3, 0.7)
            slip_fault = fault
        fault = self._armed("collision", self._collision_done)
        intruder: Fault | None = None
        if fault is not None:
            self._collision_done.add(self.task_index)
            intruder = fault
            s = fault.at if fault.at is not None else self.rng.uniform(0.4, 0.7)
            qs = [a + d * (s * s * (3 - 2 * s)) for a, d in zip(q0, dq)]
            p = self.kin.fk(qs).compose(self.grasp_rel)
            self._add_obstacle(p.x, p.y, 0.03, 0.15, transient=True)
        stop: _Stop | None = None
        for k in range(1, n + 1):
            s = k / n
            e = s * s * (3 - 2 * s)
            q = tuple(a + d * e for a, d in zip(q0, dq))
            tip_k = self.kin.fk(q)
            if slip_at is not None and s >= slip_at and self.held:
                slipped = self.held
                self._fired([slip_fault])
                self._slip()
                slip_at = None
            self.q = q  # type: ignore[assignment]
            fx, fy = self._step(tip_k)
            if math.hypot(fx, fy) > XY_STOP_FORCE:
                stop = _Stop(f"protective stop: contact force {math.hypot(fx, fy):.0f} N")
                self._fired(self._obstacle_faults(tip_k.x, tip_k.y, 0.1) + ([intruder] if intruder else []))
                break
        self._wait(SETTLE_TIME)
        self.in_position = stop is None
        if stop:
            return stop
        if slipped is not None:
            self._come_to_rest(slipped)
        if holding and self.held is None:
            return _Stop("grasp lost during transfer")
        return ""

    def _withdraw_intruders(self) -> None:
        """Whatever entered the arm's path has left by the next operation."""
        for ob in [ob for ob in self.obstacles if ob.transient]:
            self.space.remove(ob.body, ob.shape)
            self.obstacles.remove(ob)

    def _come_to_rest(self, o: Obj, limit: float = 1.0) -> None:
        """Let a dropped part slide to rest, then keep it there."""
        for _ in range(round(limit / DT)):
            if o.body.velocity.length < 1e-3:
                break
            self._step()
        o.body.velocity = (0.0, 0.0)
        o.body.angular_velocity = 0.0
        o.body.body_type = pymunk.Body.KINEMATIC
        o.z = self._support_under(o)

    def _slip(self) -> None:
        """The held part leaves the gripper with the gripper's velocity."""
        o = self.held
        assert o is not None
        v = self.flange.velocity
        self.held = None
        self.grasp_rel = Pose(0.0, 0.0, 0.0)
        self.grasp_drop = 0.0
        o.body.body_type = pymunk.Body.DYNAMIC
        o.body.mass = o.part.mass
        sh = o.part.shape
        o.body.moment = (pymunk.moment_for_circle(o.part.mass, 0, sh.dims[0]) if sh.kind == "circle"
                         else pymunk.moment_for_box(o.part.mass, sh.dims[:2]))
        o.body.velocity = v
        o.body.velocity_func = _table_friction
        for s in o.shapes:
            s.filter = _filter(CAT_PART)
        o.z = self._support_under(o)

    def _support_under(self, o: Obj) -> float:
        """Height of the highest thing beneath `o`'s footprint (0 = table)."""
        z = 0.0
        for other in self._overlapping(o.shapes, exclude={o.name}):
            if isinstance(other, Obj) and other.top <= o.z + 1e-6:
                z = max(z, other.top)
        return z

    def _overlapping(self, shapes: Sequence[pymunk.Shape], exclude: set[str]) -> list[Obj | Obstacle]:
        owners: dict[int, Obj | Obstacle] = {}
        for o in self.objects.values():
            for s in o.shapes:
                owners[id(s)] = o
        for ob in self.obstacles:
            owners[id(ob.shape)] = ob
        found: list[Obj | Obstacle] = []
        for s in shapes:
            old = s.filter
            s.filter = QUERY_FILTER
            try:
                hits = self.space.shape_query(s)
            finally:
                s.filter = old
            for h in hits:
                own = owners.get(id(h.shape))
                if own is None or (isinstance(own, Obj) and own.name in exclude):
                    continue
                if h.contact_point_set.points and all(abs(p.distance) < 2e-4 for p in h.contact_point_set.points):
                    continue   # merely touching edges (a shape wholly inside another reports a positive depth)
                if own not in found:
                    found.append(own)
        return found

    def _vertical_motion(self, z_goal: float, speed: float,
                         obstacle_z: float | None, contact_xy: tuple[float, float] | None,
                         resist: Callable[[float], float] | None = None,
                         seat_z: float | None = None) -> tuple[float, bool]:
        """Move the quill to z_goal; returns (max reaction, reached).

        Reaction model: a stiff spring below `obstacle_z` (the height where the
        load or fingers meet something), a friction force `resist(z)` while
        inserting, and at `seat_z` the bottom of the seat, pressed to
        SEAT_FORCE. The motion stops at Z_STOP_FORCE.
        """
        step = speed * DT
        peak = 0.0
        direction = -1 if z_goal < self.z else 1
        cx, cy = contact_xy if contact_xy else self.tip_pose[:2]
        while True:
            if direction < 0 and self.z <= z_goal + 1e-9:
                break
            if direction > 0 and self.z >= z_goal - 1e-9:
                break
            nz = self.z + direction * step
            nz = max(nz, z_goal) if direction < 0 else min(nz, z_goal)
            # load bottom height after this step
            bottom = nz - (self.grasp_drop if self.held else 0.0)
            f = 0.0
            if direction < 0 and obstacle_z is not None and bottom < obstacle_z:
                f = Z_STIFFNESS * (obstacle_z - bottom)
            elif resist is not None:
                f = resist(bottom)
            self._vertical = [((cx, cy, bottom), (0.0, 0.0, f))]
            if f > Z_STOP_FORCE:
                peak = max(peak, f)
                self._step()
                return peak, False
            self.z = nz
            if self.held:
                self.held.z = bottom
            peak = max(peak, f)
            self._step()
        if seat_z is not None:
            # press home: the force ramps against the seat's bottom
            for k in range(1, 6):
                f = SEAT_FORCE * k / 5
                self._vertical = [((cx, cy, self.z - self.grasp_drop), (0.0, 0.0, f))]
                peak = max(peak, f)
                self._step()
        self._vertical = []
        return peak, True

    def op_descend(self) -> str | _Stop:
        if self.level != "up":
            return _Stop(f"already at level {self.level}")
        tgt = self.target
        self._set_level("down")
        exclude: set[str] = set()
        if self.held:
            exclude.add(self.held.name)
            if tgt and tgt.mate:
                bottom_goal = tgt.mate.z + tgt.mate.depth
                exclude |= self._seat_objects(tgt)
            else:
                bottom_goal = 0.0
            z_goal = bottom_goal + self.grasp_drop
            probe = self.held.shapes
        else:
            under = self._grasp_candidate()
            if tgt and tgt.kind == "tool_place":
                z_goal = TOOL_SEAT_Z
            elif under is not None:
                z_goal = under.z + GRASP_FRACTION * under.part.shape.height
                exclude.add(under.name)
            else:
                z_goal = 0.01
            probe = [pymunk.Circle(self.flange, 0.004)]
        blockers = [b for b in self._overlapping(probe, exclude)
                    if (b.top if isinstance(b, Obj) else b.height) > z_goal - (self.grasp_drop if self.held else 0.0) + 1e-6]
        obstacle_z = None
        contact = None
        if blockers:
            top = max(b.top if isinstance(b, Obj) else b.height for b in blockers)
            obstacle_z = top
            b0 = blockers[0]
            contact = (b0.pose.x, b0.pose.y) if isinstance(b0, Obj) else tuple(b0.body.position)
            for b in blockers:
                if isinstance(b, Obstacle) and not b.transient:
                    self._fired(self._obstacle_faults(*b.body.position))
        if self.held and not (tgt and tgt.mate) and obstacle_z is None:
            obstacle_z = bottom_goal + 0.0005   # touch down on the support
        peak, reached = self._vertical_motion(z_goal, self.layout.arm.vertical_speed, obstacle_z, contact)
        self.in_position = reached
        if not reached:
            return _Stop(f"descent stopped at z={self.z:.3f} m: reaction {peak:.0f} N")
        return ""

    def _seat_objects(self, tgt: Target) -> set[str]:
        names = set()
        assert tgt.mate is not None and tgt.product is not None
        mates = self.layout.products[tgt.product]
        for base in tgt.mate.seats:
            o = self._seated_at(tgt, mates[base])
            if o:
                names.add(o.name)
        return names

    def _seated_at(self, tgt: Target, m: MateSpec, include_held: bool = False) -> Obj | None:
        assert tgt.fixture_pose is not None
        want = tgt.fixture_pose.compose(m.rel)
        for o in self.objects.values():
            if (o.part.name == m.part and abs(o.z - m.z) < 5e-4 and (include_held or o is not self.held)
                    and self._at(o.pose, want)):
                return o
        return None

    def _flaw_point(self, pose: Pose, rel: tuple[float, float], spread: float) -> tuple[float, float]:
        """A point within `spread` of `rel` (in the frame of `pose`), in the world."""
        r = spread * math.sqrt(self.rng.random())
        a = self.rng.uniform(0, 2 * math.pi)
        p = pose.compose(Pose(rel[0] + r * math.cos(a), rel[1] + r * math.sin(a), 0.0))
        return (p.x, p.y)

    def _grasp_candidate(self) -> Obj | None:
        """The topmost part whose footprint contains the fingertip axis."""
        tip = self.tip_pose
        best = None
        for o in self.objects.values():
            if o is self.held or o.in_chute:
                continue
            if any(s.point_query((tip.x, tip.y)).distance < 0 for s in o.shapes):
                if best is None or o.top > best.top:
                    best = o
        return best

    def op_press(self) -> str | _Stop:
        tgt = self.target
        if self.level != "down" or not self.held or not tgt or not tgt.mate:
            return _Stop("press needs a held part lowered onto a mate pose")
        m = tgt.mate
        assert tgt.product is not None
        self._set_level("pressing")
        aligned = self._at(self.held.pose, tgt.pose, POS_TOL) and self.held.part.name == m.part
        stop_z: float | None = None
        offset = (tgt.pose.x, tgt.pose.y)
        if not aligned:
            stop_z = m.z + m.depth - 0.0005
        else:
            self._bind_flaws(self.held, m.comp)
            if SELF in self.held.flaws:
                # out of tolerance: it jams at the entry of its seat, all round
                stop_z = m.z + m.depth * self.rng.uniform(0.8, 0.92)
                self._fired(f for f in self.faults if f.kind == "defective" and f.seat == SELF
                            and f.target in (self.held.name, m.comp))
                offset = self._flaw_point(tgt.pose, (0.0, 0.0), FLAW_SPREAD / 3)
            else:
                mates = self.layout.products[tgt.product]
                for base in m.seats:
                    o = self._seated_at(tgt, mates[base])
                    if o is not None and ("*" in o.flaws or m.comp in o.flaws):
                        # the flaw sits where the part bears on that seat: an
                        # off-centre reaction at a height of the flaw's
                        stop_z = m.z + m.depth * self.rng.uniform(0.35, 0.65)
                        self._fired(f for f in self.faults if f.kind == "defective" and f.target in (o.name, base)
                                    and f.seat in (None, m.comp))
                        offset = self._flaw_point(tgt.pose, m.contact(base), FLAW_SPREAD)
                        break
        f_ins = self.held.part.insertion_force

        def resist(bottom: float) -> float:
            if stop_z is not None and bottom < stop_z:
                return Z_STIFFNESS * (stop_z - bottom) + f_ins
            return f_ins

        peak, reached = self._vertical_motion(m.z + self.grasp_drop, PRESS_SPEED, None, offset, resist,
                                              seat_z=m.z)
        self.in_position = reached
        if not reached:
            return _Stop(f"insertion stopped {1000 * (self.z - self.grasp_drop - m.z):.1f} mm short "
                         f"of depth: reaction {peak:.0f} N")
        return ""

    def op_ascend(self) -> str | _Stop:
        if self.level == "up":
            self.in_position = True     # the quill is where an ascent takes it
            return ""
        self._vertical = []
        self._set_level("up")
        _, self.in_position = self._vertical_motion(self.layout.arm.z_up, self.layout.arm.vertical_speed, None, None)
        return ""

    # --- gripper and tools ---------------------------------------------------
    def op_grip(self, expected: str | None = None) -> str | _Stop:
        if self.tool is None:
            self._wait(GRIP_TIME)
            return _Stop("no tool attached")
        if self.held:
            self._wait(GRIP_TIME)
            return _Stop("gripper already closed on a part")
        broken = any(f.kind == "toolbreak" and f.target == self.tool.name for f in self.faults)
        cand = self._grasp_candidate() if self.level != "up" else None
        if cand is not None and abs(self.z - (cand.z + GRASP_FRACTION * cand.part.shape.height)) > 0.003:
            cand = None
        self._wait(GRIP_TIME)
        if broken:
            self._fired(f for f in self.faults if f.kind == "toolbreak" and f.target == self.tool.name)
            return _Stop("jaws did not close")
        if cand is None or cand.part.name not in self.tool.grasps:
            return _Stop("jaws closed on nothing")
        self.held = cand
        self.grasp_rel = self.tip_pose.inverse().compose(cand.pose)
        self.grasp_drop = self.z - cand.z
        cand.body.body_type = pymunk.Body.KINEMATIC
        self._set_level(self.level)
        self._wait(0.02)
        note = f"holding a {cand.part.name}"
        return note if expected in (None, cand.name) else note + f" (expected {expected})"

    def op_release(self) -> str | _Stop:
        if not self.held:
            self._wait(GRIP_TIME)
            return _Stop("nothing to release")
        o = self.held
        self.held = None
        self.grasp_rel = Pose(0.0, 0.0, 0.0)
        self.grasp_drop = 0.0
        for s in o.shapes:
            s.filter = _filter(CAT_PART)
        o.body.velocity = (0.0, 0.0)
        o.body.angular_velocity = 0.0
        tgt = self.target
        if not (tgt and tgt.mate and self.level == "pressing"):
            o.z = self._support_under(o)
        self._wait(GRIP_TIME)
        return ""

    def op_attach_tool(self, expected: str | None = None) -> str | _Stop:
        self._wait(0.4)
        if self.tool:
            return _Stop("tool changer already locked")
        if self.level == "up":
            return _Stop("tool changer not engaged: quill is up")
        tip = self.tip_pose
        for t in self.tools.values():
            p = t.body.position
            if math.hypot(p.x - tip.x, p.y - tip.y) <= POS_TOL and self._ang_ok(Pose(p.x, p.y, t.body.angle), tip):
                self.tool = t
                self._set_level(self.level)
                return "" if expected in (None, t.name) else f"attached {t.name} (expected {expected})"
        return _Stop("tool changer found no tool")

    def op_detach_tool(self) -> str | _Stop:
        self._wait(0.4)
        if not self.tool:
            return _Stop("no tool attached")
        tgt = self.target
        if self.level == "up" or not tgt or tgt.kind != "tool_place":
            return _Stop("tool can only be detached in a tool place")
        place = self.layout.tool_places[tgt.args[0]]
        for t in self.tools.values():
            if t is not self.tool and math.hypot(t.body.position.x - place.x, t.body.position.y - place.y) < 0.01:
                return _Stop("tool place is occupied")
        t = self.tool
        self.tool = None
        t.shape.filter = NO_COLLIDE
        t.body.velocity = (0.0, 0.0)
        t.body.angular_velocity = 0.0
        return ""

    # --- cell devices ---------------------------------------------------------------
    def op_feed(self, feeder: str, obj: str, part: str | None = None) -> str | _Stop:
        spec = self.layout.feeders.get(feeder)
        if spec is None:
            return _Stop(f"no feeder {feeder}")
        if obj in self.objects:
            return _Stop(f"object name {obj} already in use")
        self._wait(FEED_TIME)
        if self.feeder_stock[feeder] <= 0:
            self._fired(f for f in self.faults if f.kind == "empty" and f.target == feeder)
            return _Stop("no part reached the feeder slot")
        jammed = any(f.kind == "jam" and f.target == feeder for f in self.faults)
        slot_busy = self._occupant(spec.pose) is not None
        self.feeder_stock[feeder] -= 1
        if jammed or slot_busy:
            self._fired(f for f in self.faults if f.kind == "jam" and f.target == feeder)
            o = self._spawn(obj, spec.part, spec.pose.compose(Pose(-0.09, 0.0, 0.0)), 0.0)
            o.in_chute = feeder
            return _Stop("no part reached the feeder slot")
        self._spawn(obj, spec.part, spec.pose, 0.0)
        return ""

    def _convey(self, pal: Pallet, goal: Pose) -> None:
        start = Pose(pal.body.position.x, pal.body.position.y, pal.body.angle)
        riders = [o for o in self.objects.values()
                  if o is not self.held and o.body.body_type == pymunk.Body.KINEMATIC and
                  self._on_pallet(o, start, pal.size)]
        rels = [(o, start.inverse().compose(o.pose)) for o in riders]
        dist = math.hypot(goal.x - start.x, goal.y - start.y)
        n = max(1, math.ceil(dist / CONVEYOR_SPEED / DT))
        for k in range(1, n + 1):
            s = k / n
            p = Pose(start.x + (goal.x - start.x) * s, start.y + (goal.y - start.y) * s,
                     start.th + (goal.th - start.th) * s)

            def move() -> None:
                self._drive(pal.body, p)
                for o, rel in rels:
                    self._drive(o.body, p.compose(rel))
            self._step(extra=move)
        for b in [pal.body] + [o.body for o, _ in rels]:
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0

    @staticmethod
    def _on_pallet(o: Obj, pp: Pose, size: tuple[float, float]) -> bool:
        rel = pp.inverse().compose(o.pose)
        return abs(rel.x) <= size[0] / 2 and abs(rel.y) <= size[1] / 2 and o.z < 0.02

    def op_pallet_in(self, pal: str, system: str) -> str | _Stop:
        p = self.pallets.get(pal)
        if p is None or system not in self.layout.pallet_systems:
            return _Stop(f"no pallet {pal} or pallet system {system}")
        if p.at is not None:
            return _Stop(f"{pal} is already presented")
        if any(q.at == system for q in self.pallets.values()):
            self._wait(0.5)
            return _Stop(f"{system} slot is occupied")
        self._convey(p, self.layout.pallet_systems[system])
        p.at = system
        return ""

    def op_pallet_out(self, pal: str, system: str) -> str | _Stop:
        p = self.pallets.get(pal)
        if p is None or p.at != system:
            self._wait(0.5)
            return _Stop(f"{pal} is not in {system}")
        self._convey(p, self.layout.pallets[pal].park)
        p.at = None
        return ""

    def op_set_fixture(self, fixture: str, product: str) -> str | _Stop:
        if fixture not in self.fixture_product or product not in self.layout.products:
            return _Stop(f"no fixture {fixture} or product {product}")
        self._wait(1.0)
        self.fixture_product[fixture] = product
        return ""

    # --- maintenance (a person or a service device) --------------------------------
    def op_clear_jam(self, feeder: str) -> str | _Stop:
        """The chute is cleared: what is stuck in it is taken away, parts arrive again."""
        if feeder not in self.layout.feeders:
            return _Stop(f"no feeder {feeder}")
        self._wait(MAINTENANCE_TIME)
        for o in [o for o in self.objects.values() if o.in_chute == feeder]:
            self._take_away(o)
        self.faults = [f for f in self.faults if not (f.kind == "jam" and f.target == feeder)]
        return ""

    def op_refill(self, feeder: str) -> str | _Stop:
        spec = self.layout.feeders.get(feeder)
        if spec is None:
            return _Stop(f"no feeder {feeder}")
        self._wait(MAINTENANCE_TIME)
        self.faults = [f for f in self.faults if not (f.kind == "empty" and f.target == feeder)]
        self.feeder_stock[feeder] = spec.stock
        return ""

    def op_repair_tool(self, tool: str) -> str | _Stop:
        if tool not in self.tools:
            return _Stop(f"no tool {tool}")
        self._wait(MAINTENANCE_TIME)
        self.faults = [f for f in self.faults if not (f.kind == "toolbreak" and f.target == tool)]
        return ""

    def op_remove_foreign_object(self) -> str | _Stop:
        """The table is cleared of foreign objects (a person looks over the work
        area, not only where the arm stopped: the arm may have moved since)."""
        self._wait(MAINTENANCE_TIME)
        near = list(self.obstacles)
        for ob in near:
            self.space.remove(ob.body, ob.shape)
            self.obstacles.remove(ob)
        return f"removed {len(near)} foreign object(s)"

    def _take_away(self, o: Obj) -> None:
        self.space.remove(o.body, *o.shapes)
        del self.objects[o.name]

    # --- sensors ------------------------------------------------------------------
    def presence(self) -> dict[str, Any]:
        """Presence sensors: what a supervisor can see without ground truth."""
        L = self.layout
        where = self._positions()
        feeders = {}
        for f, spec in L.feeders.items():
            feeders[f] = {"slot": self._occupant(spec.pose, where=where) is not None,
                          "chute": any(o.in_chute == f for o in self.objects.values())}
        tool_places = {}
        for tp, pose in L.tool_places.items():
            tool_places[tp] = any(t is not self.tool and
                                  math.hypot(t.body.position.x - pose.x, t.body.position.y - pose.y) < 0.005
                                  for t in self.tools.values())
        systems = {ps: next((p.name for p in self.pallets.values() if p.at == ps), None)
                   for ps in L.pallet_systems}
        stock: dict[str, bool] = {}
        for p in self.pallets.values():
            if p.at is None:
                continue
            pp = Pose(p.body.position.x, p.body.position.y, p.body.angle)
            for s in L.pallets[p.name].slots:
                stock[s.name] = self._occupant(pp.compose(s.rel), where=where) is not None
        return {"gripper_holding": self.held is not None,
                "tool": self.tool.name if self.tool else None,
                "level": self.level,
                "quill_z": round(self.z, 4),
                "in_position": self.in_position,
                "tool_places": tool_places,
                "feeders": feeders,
                "pallet_systems": systems,
                "pallet_slots": stock,
                "fixtures": dict(self.fixture_product),
                "mates": self.mates_occupied()}

    def mates_occupied(self) -> dict[str, bool]:
        out: dict[str, bool] = {}
        for fix, prod in self.fixture_product.items():
            if prod is None:
                continue
            fpose = self.layout.fixtures[fix].pose
            for comp, m in self.layout.products[prod].items():
                tgt = Target("mate", (prod, comp), fpose.compose(m.rel), m, fpose, prod)
                out[comp] = self._seated_at(tgt, m, include_held=True) is not None
        return out

    def assembled(self) -> list[str]:
        return [c for c, ok in self.mates_occupied().items() if ok]

    # --- rendering data -------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """Plain-data picture of the cell, for rendering."""
        L = self.layout

        def shape_desc(name: str, part: PartType, pose: Pose, z: float, **extra: Any) -> dict[str, Any]:
            return {"name": name, "part": part.name, "kind": part.shape.kind, "dims": part.shape.dims,
                    "x": pose.x, "y": pose.y, "th": pose.th, "z": z, "h": part.shape.height, **extra}

        fixtures = []
        for f, spec in L.fixtures.items():
            prod = self.fixture_product[f]
            mates = []
            if prod:
                for comp, m in L.products[prod].items():
                    p = spec.pose.compose(m.rel)
                    mates.append({"comp": comp, "x": p.x, "y": p.y, "th": p.th,
                                  "kind": L.parts[m.part].shape.kind, "dims": L.parts[m.part].shape.dims})
            fixtures.append({"name": f, "x": spec.pose.x, "y": spec.pose.y, "th": spec.pose.th,
                             "size": spec.size, "product": prod, "mates": mates})
        return {
            "t": self.t, "label": self.task_label, "index": self.task_index,
            "table": L.table,
            "arm": {"base": L.arm.base, "elbow": self.kin.elbow_point(self.q), "tip": tuple(self.tip_pose),
                    "z": self.z, "level": self.level, "z_up": L.arm.z_up},
            "tool_places": [{"name": n, "x": p.x, "y": p.y, "th": p.th} for n, p in L.tool_places.items()],
            "tools": [{"name": t.name, "x": t.body.position.x, "y": t.body.position.y, "th": t.body.angle,
                       "size": t.size, "mounted": t is self.tool} for t in self.tools.values()],
            "feeders": [{"name": n, "x": s.pose.x, "y": s.pose.y, "th": s.pose.th} for n, s in L.feeders.items()],
            "pallets": [{"name": p.name, "x": p.body.position.x, "y": p.body.position.y, "th": p.body.angle,
                         "size": p.size} for p in self.pallets.values()],
            "pallet_systems": [{"name": n, "x": p.x, "y": p.y, "th": p.th} for n, p in L.pallet_systems.items()],
            "fixtures": fixtures,
            "parts": sorted((shape_desc(o.name, o.part, o.pose, o.z, held=o is self.held)
                             for o in self.objects.values()), key=lambda d: d["z"]),
            "obstacles": [{"x": ob.body.position.x, "y": ob.body.position.y, "th": ob.body.angle,
                           "size": ob.size, "h": ob.height} for ob in self.obstacles],
        }


def _box(side: float) -> Any:
    return PartShape("box", (side, side), 0.0)


def footprints_overlap(pa: Pose, a: Any, pb: Pose, b: Any, margin: float = 0.001) -> bool:
    """Do two footprints (circle or box shapes at poses) overlap, with a
    clearance `margin`? Separating axes for boxes, nearest points for circles."""
    if a.kind == "circle" and b.kind == "circle":
        return math.hypot(pa.x - pb.x, pa.y - pb.y) < a.dims[0] + b.dims[0] + margin
    if a.kind == "circle":
        pa, a, pb, b = pb, b, pa, a
    if b.kind == "circle":
        rel = pa.inverse().compose(pb)
        hx, hy = a.dims[0] / 2, a.dims[1] / 2
        dx = max(abs(rel.x) - hx, 0.0)
        dy = max(abs(rel.y) - hy, 0.0)
        return math.hypot(dx, dy) < b.dims[0] + margin
    corners = []
    for p, sh in ((pa, a), (pb, b)):
        hx, hy = sh.dims[0] / 2, sh.dims[1] / 2
        c, s = math.cos(p.th), math.sin(p.th)
        corners.append([(p.x + c * x - s * y, p.y + s * x + c * y) for x, y in
                        ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))])
    for p in (pa, pb):
        for ax in ((math.cos(p.th), math.sin(p.th)), (-math.sin(p.th), math.cos(p.th))):
            pr = [[x * ax[0] + y * ax[1] for x, y in cs] for cs in corners]
            if max(pr[0]) + margin <= min(pr[1]) or max(pr[1]) + margin <= min(pr[0]):
                return False
    return True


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
