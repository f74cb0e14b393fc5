"""The things in the simulated cell and how they collide, plus the controller's constants.

Plain records (a part, a tool, an obstacle, a pallet, a resolved target) that
the world, the motions, the ops and the sensors share. Collision categories
encode the quill's vertical level in the top view: see `sim.cell`.
"""
from __future__ import annotations

from dataclasses import dataclass

import pymunk

from .layout import MateSpec, PartType, Pose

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
HOME_TOL = 5e-4         # m: a part this close to its seated height is home (the mate sensor)
ANG_TOL = 0.05          # rad
GRASP_FRACTION = 0.6    # fingertips close this far up a part's height
FINGER_PROBE_RADIUS = 0.004   # m: what the empty fingers' descent meets (kb/product_checks.kb)
TOOL_SEAT_Z = 0.02      # fingertip height when a tool sits in its place
FLAW_SPREAD = 0.0015    # m: a flaw lies within this radius of its seat's contact point
TABLE_FRICTION = 4.0    # m/s^2: deceleration of a part sliding on the table (mu g)
MAINTENANCE_TIME = 5.0  # s: clearing a chute, refilling a feeder, replacing a gripper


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
    """A gripper in the magazine or on the flange (it never collides: its load does)."""

    name: str
    body: pymunk.Body
    shape: pymunk.Shape
    size: tuple[float, float]
    grasps: frozenset[str]


@dataclass
class Obstacle:
    """A foreign object on the table (ground truth: only contact forces reveal it)."""

    body: pymunk.Body
    shape: pymunk.Shape
    size: float
    height: float
    transient: bool = False   # an intruder that withdraws after the arm stops


@dataclass
class Pallet:
    """A pallet, parked or presented by a pallet system; its parts ride on it."""

    name: str
    body: pymunk.Body
    size: tuple[float, float]
    at: str | None = None   # pallet system presenting it, or None when parked


@dataclass
class Target:
    """A move spec such as ('mate', product, comp) resolved against the cell's state."""

    kind: str
    args: tuple
    pose: Pose                        # where the load (or the fingers) goes
    mate: MateSpec | None = None
    fixture_pose: Pose | None = None
    product: str | None = None


@dataclass
class Stop:
    """Why a motion ended early."""

    note: str


def shape_filter(cat: int) -> pymunk.ShapeFilter:
    """The collision filter of a category: which levels and kinds of thing meet."""
    # Tall foreign objects do not collide with parts: one dropped onto a
    # pallet must stay where it was put, not be ejected by the stock beneath.
    masks = {CAT_LOAD_UP: CAT_TALL, CAT_LOAD_DOWN: CAT_TALL | CAT_PART,
             CAT_PART: CAT_LOAD_DOWN, CAT_TALL: CAT_LOAD_UP | CAT_LOAD_DOWN | CAT_TALL}
    return pymunk.ShapeFilter(categories=cat, mask=masks[cat])


QUERY_FILTER = pymunk.ShapeFilter(categories=CAT_LOAD_DOWN, mask=CAT_PART | CAT_TALL)
NO_COLLIDE = pymunk.ShapeFilter(categories=0, mask=0)


def table_friction(body: pymunk.Body, gravity: tuple[float, float], damping: float, dt: float) -> None:
    """Coulomb friction of a body sliding on the table."""
    pymunk.Body.update_velocity(body, gravity, damping, dt)
    v = body.velocity
    speed = v.length
    if speed > 0:
        body.velocity = v * max(0.0, 1.0 - TABLE_FRICTION * dt / speed)
    body.angular_velocity *= max(0.0, 1.0 - 20.0 * dt)
