"""The cell layout as typed data, built from plain fact tuples.

The kb owns the layout (kb/cell_layout.kb); sim must not parse Prolog, so the
kb glue hands over ground facts as tuples ``(functor, arg1, ...)`` and
`CellLayout.from_facts` turns them into dataclasses. Unknown predicates are
ignored (the kb may carry more than sim needs); missing essentials raise
`LayoutError`.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import NamedTuple


class LayoutError(ValueError):
    """The facts do not describe a usable cell."""


class Pose(NamedTuple):
    """A planar pose: position in metres, heading in radians."""

    x: float
    y: float
    th: float = 0.0

    def compose(self, other: Pose) -> Pose:
        """self ∘ other: `other` expressed in self's frame, mapped to the world."""
        c, s = math.cos(self.th), math.sin(self.th)
        return Pose(self.x + c * other.x - s * other.y,
                    self.y + s * other.x + c * other.y,
                    self.th + other.th)

    def inverse(self) -> Pose:
        c, s = math.cos(self.th), math.sin(self.th)
        return Pose(-(c * self.x + s * self.y), s * self.x - c * self.y, -self.th)


@dataclass(frozen=True)
class ArmSpec:
    base: tuple[float, float]
    l1: float
    l2: float
    limits: tuple[tuple[float, float], ...]   # per joint (shoulder, elbow, wrist)
    speeds: tuple[float, ...]                 # rad/s per joint
    z_up: float
    vertical_speed: float


@dataclass(frozen=True)
class PartShape:
    kind: str                 # "circle" or "box"
    dims: tuple[float, ...]   # (r,) or (length, width)
    height: float

    def half_extent(self) -> float:
        """Radius of the smallest circle around the footprint."""
        if self.kind == "circle":
            return self.dims[0]
        return math.hypot(self.dims[0], self.dims[1]) / 2


@dataclass(frozen=True)
class PartType:
    name: str
    shape: PartShape
    mass: float
    insertion_force: float
    colour: tuple[int, int, int] | None = None   # how pictures draw it (None: a grey)


@dataclass(frozen=True)
class FeederSpec:
    name: str
    pose: Pose
    part: str
    stock: int


@dataclass(frozen=True)
class StockSlot:
    name: str
    part: str
    rel: Pose


@dataclass(frozen=True)
class PalletSpec:
    name: str
    park: Pose
    size: tuple[float, float]
    slots: tuple[StockSlot, ...]


@dataclass(frozen=True)
class FixtureSpec:
    name: str
    pose: Pose
    size: tuple[float, float]


@dataclass(frozen=True)
class MateSpec:
    comp: str
    part: str
    rel: Pose          # in the fixture frame
    z: float           # seated bottom height
    depth: float       # insertion travel
    seats: tuple[str, ...]
    contacts: dict[str, tuple[float, float]] = field(default_factory=dict)
    # where the part bears on each seat, in the part's frame (default: its centre)

    def contact(self, base: str) -> tuple[float, float]:
        return self.contacts.get(base, (0.0, 0.0))


@dataclass(frozen=True)
class ToolSpec:
    name: str
    home: str
    size: tuple[float, float]
    grasps: frozenset[str]


@dataclass
class CellLayout:
    arm: ArmSpec
    table: tuple[float, float, float, float]
    tool_places: dict[str, Pose]
    tools: dict[str, ToolSpec]
    feeders: dict[str, FeederSpec]
    pallet_systems: dict[str, Pose]
    pallets: dict[str, PalletSpec]
    fixtures: dict[str, FixtureSpec]
    products: dict[str, dict[str, MateSpec]]
    parts: dict[str, PartType]
    table_spots: dict[str, tuple[float, float]] = field(default_factory=dict)

    @classmethod
    def from_facts(cls, facts: Iterable[tuple]) -> CellLayout:
        """Build the layout from ``(functor, *args)`` tuples."""
        by: dict[str, list[tuple]] = {}
        for f in facts:
            if not f or not isinstance(f[0], str):
                raise LayoutError(f"not a fact tuple: {f!r}")
            by.setdefault(f[0], []).append(tuple(f[1:]))

        def rows(name: str, arity: int, required: bool = True) -> list[tuple]:
            got = [r for r in by.get(name, []) if len(r) == arity]
            if required and not got:
                raise LayoutError(f"layout lacks {name}/{arity}")
            return got

        def num(v: object, what: str) -> float:
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise LayoutError(f"{what}: expected a number, got {v!r}")
            return float(v)

        arm_rows = rows("arm", 5)
        robot, bx, by_, l1, l2 = arm_rows[0]
        lim = {int(j): (num(a, "joint_limit"), num(b, "joint_limit"))
               for r, j, a, b in rows("joint_limit", 4) if r == robot}
        spd = {int(j): num(v, "joint_speed") for r, j, v in rows("joint_speed", 3) if r == robot}
        for j in (1, 2, 3):
            if j not in lim or j not in spd:
                raise LayoutError(f"joint {j} of {robot} lacks a limit or speed")
        z_up = [num(z, "z_level") for r, lvl, z in rows("z_level", 3) if r == robot and lvl == "up"]
        vs = [num(v, "vertical_speed") for r, v in rows("vertical_speed", 2) if r == robot]
        if not z_up or not vs:
            raise LayoutError(f"{robot} lacks z_level(up) or vertical_speed")
        arm = ArmSpec((num(bx, "arm"), num(by_, "arm")), num(l1, "arm"), num(l2, "arm"),
                      tuple(lim[j] for j in (1, 2, 3)), tuple(spd[j] for j in (1, 2, 3)),
                      z_up[0], vs[0])

        def pose(r: tuple, what: str) -> Pose:
            return Pose(*(num(v, what) for v in r))

        tool_places = {r[0]: pose(r[1:], "tool_place_pose") for r in rows("tool_place_pose", 4)}
        homes = {t: tp for t, tp in rows("tool_home", 2)}
        sizes = {t: (num(a, "tool_shape"), num(b, "tool_shape")) for t, a, b in rows("tool_shape", 3)}
        grasps: dict[str, set[str]] = {}
        for t, p in rows("tool_grasps", 2):
            grasps.setdefault(t, set()).add(p)
        tools = {}
        for t, tp in homes.items():
            if tp not in tool_places:
                raise LayoutError(f"tool {t} has home {tp}, which is not a tool place")
            tools[t] = ToolSpec(t, tp, sizes.get(t, (0.04, 0.025)), frozenset(grasps.get(t, ())))

        parts: dict[str, PartType] = {}
        mass = {p: num(m, "part_mass") for p, m in rows("part_mass", 2)}
        force = {p: num(f, "insertion_force") for p, f in rows("insertion_force", 2, False)}
        colour = {p: tuple(int(num(c, "part_colour")) for c in rgb) for p, *rgb in rows("part_colour", 4, False)}
        for p, kind, r, h in rows("part_shape", 4, False):
            parts[p] = PartType(p, PartShape(kind, (num(r, "part_shape"),), num(h, "part_shape")),
                                mass.get(p, 0.02), force.get(p, 3.0), colour.get(p))  # type: ignore[arg-type]
        for p, kind, ln, w, h in rows("part_shape", 5, False):
            parts[p] = PartType(p, PartShape(kind, (num(ln, "part_shape"), num(w, "part_shape")),
                                             num(h, "part_shape")),
                                mass.get(p, 0.02), force.get(p, 3.0), colour.get(p))  # type: ignore[arg-type]
        if not parts:
            raise LayoutError("layout lacks part_shape facts")

        def known_part(p: str, where: str) -> str:
            if p not in parts:
                raise LayoutError(f"{where} refers to part type {p!r} without a part_shape")
            return p

        fd_part = {f: p for f, p in rows("feeder_part", 2)}
        fd_stock = {f: int(n) for f, n in rows("feeder_stock", 2, False)}
        feeders = {r[0]: FeederSpec(r[0], pose(r[1:], "feeder_pose"),
                                    known_part(fd_part.get(r[0], "?"), f"feeder {r[0]}"),
                                    fd_stock.get(r[0], 10))
                   for r in rows("feeder_pose", 4)}

        slots: dict[str, list[StockSlot]] = {}
        for pal, slot, part, dx, dy, th in rows("pallet_stock_slot", 6):
            slots.setdefault(pal, []).append(
                StockSlot(slot, known_part(part, f"slot {slot}"), pose((dx, dy, th), "pallet_stock_slot")))
        psize = {p: (num(a, "pallet_size"), num(b, "pallet_size")) for p, a, b in rows("pallet_size", 3)}
        pallets = {r[0]: PalletSpec(r[0], pose(r[1:], "pallet_park_pose"), psize.get(r[0], (0.1, 0.12)),
                                    tuple(slots.get(r[0], ())))
                   for r in rows("pallet_park_pose", 4)}
        systems = {r[0]: pose(r[1:], "pallet_slot_pose") for r in rows("pallet_slot_pose", 4)}

        fsize = {f: (num(a, "fixture_size"), num(b, "fixture_size")) for f, a, b in rows("fixture_size", 3, False)}
        fixtures = {r[0]: FixtureSpec(r[0], pose(r[1:], "fixture_pose"), fsize.get(r[0], (0.16, 0.11)))
                    for r in rows("fixture_pose", 4)}

        seats: dict[tuple[str, str], list[str]] = {}
        for prod, comp, base in rows("mate_seat", 3, False):
            seats.setdefault((prod, comp), []).append(base)
        contacts: dict[tuple[str, str], dict[str, tuple[float, float]]] = {}
        for prod, comp, base, dx, dy in rows("seat_contact", 5, False):
            if base not in seats.get((prod, comp), ()):
                raise LayoutError(f"seat_contact({prod}, {comp}, {base}, ...): no mate_seat({prod}, {comp}, {base})")
            contacts.setdefault((prod, comp), {})[base] = (num(dx, "seat_contact"), num(dy, "seat_contact"))
        products: dict[str, dict[str, MateSpec]] = {}
        for prod, comp, part, dx, dy, th, z, depth in rows("mate_pose", 8):
            products.setdefault(prod, {})[comp] = MateSpec(
                comp, known_part(part, f"mate {comp}"), pose((dx, dy, th), "mate_pose"),
                num(z, "mate_pose"), num(depth, "mate_pose"), tuple(seats.get((prod, comp), ())),
                contacts.get((prod, comp), {}))

        tb = rows("table", 4)[0]
        spots = {s: (num(x, "table_spot"), num(y, "table_spot")) for s, x, y in rows("table_spot", 3, False)}
        return cls(arm, tuple(num(v, "table") for v in tb), tool_places, tools, feeders,  # type: ignore[arg-type]
                   systems, pallets, fixtures, products, parts, spots)
