"""Where things are and where a move should go: move specs resolved into
targets, seats and their occupants, free areas, footprints under a load.

All of it reads the world and changes nothing (the Pymunk shape queries
restore the filters they borrow), so a motion can ask before it moves.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import pymunk

from .bodies import ANG_TOL, HOME_TOL, POS_TOL, QUERY_FILTER, Obj, Obstacle, Stop, Target
from .geometry import Convex, angle_diff, box_shape, convex_separation, footprints_overlap
from .layout import MateSpec, Pose
from .protocol import UnknownOperation
from .readings import op_text
from .world import World


class Targets:
    """Spatial questions about one world."""

    def __init__(self, world: World):
        self.w = world

    # --- move specs ---------------------------------------------------------------
    def resolve(self, spec: tuple) -> Target | Stop:
        """The pose a move spec names now, e.g. ('pallet_place', pal, obj) -> a
        free slot of the held part's type (or room off the slots); a Stop if
        the cell cannot say (no such place, pallet not presented, no room).
        An unknown kind of spec is a kb bug: UnknownOperation."""
        w = self.w
        kind, args = spec[0], tuple(spec[1:])
        L = w.layout
        if kind == "mate":
            prod, comp = args
            mates = L.products.get(prod)
            if not mates or comp not in mates:
                return Stop(f"no mate pose {comp} for product {prod}")
            fix = next((f for f, p in w.fixture_product.items() if p == prod), None)
            if fix is None:
                return Stop(f"no fixture is set for {prod}")
            fpose = L.fixtures[fix].pose
            m = mates[comp]
            return Target(kind, args, fpose.compose(m.rel), m, fpose, prod)
        if kind == "tool_place":
            (tp,) = args
            if tp not in L.tool_places:
                return Stop(f"no tool place {tp}")
            return Target(kind, args, L.tool_places[tp])
        if kind == "feeder":
            (fd,) = args
            if fd not in L.feeders:
                return Stop(f"no feeder {fd}")
            return Target(kind, args, L.feeders[fd].pose)
        if kind in ("pallet_stock", "pallet_place"):
            pal, obj = args
            if pal not in w.pallets:
                return Stop(f"no pallet {pal}")
            p = w.pallets[pal]
            if p.at is None:
                return Stop(f"pallet {pal} is not presented")
            ppose = Pose(p.body.position.x, p.body.position.y, p.body.angle)
            slots = [(s, ppose.compose(s.rel)) for s in L.pallets[pal].slots]
            if kind == "pallet_stock":
                o = w.objects.get(obj)
                if o is not None and o is not w.held:
                    for s, sp in slots:
                        if self.at(o.pose, sp):
                            return Target(kind, args, sp)
                    if self.on_pallet(o, ppose, p.size):
                        return Target(kind, args, o.pose)      # put there off its stock slots
                for s, sp in slots:
                    if s.name == obj:
                        return Target(kind, args, sp)
                return Stop(f"{obj} has no place in pallet {pal}")
            part = w.held.part.name if w.held else (w.objects[obj].part.name if obj in w.objects else "")
            free = [(s, sp) for s, sp in slots if s.part == part and self.occupant(sp) is None]
            free.sort(key=lambda x: x[0].name != obj)
            if free:
                return Target(kind, args, free[0][1])
            spot = self.free_area(ppose, p.size)
            if spot is None:
                return Stop(f"no free {part} slot nor room in pallet {pal}")
            return Target(kind, args, spot)
        if kind == "table_spot":
            (obj,) = args
            if w.held is None and obj in w.objects:
                return Target(kind, args, w.objects[obj].pose)
            for name, (x, y) in sorted(L.table_spots.items()):
                pose = Pose(x, y, 0.0)
                if self.footprint_clear(pose):
                    return Target(kind, args, pose)
            return Stop("no free table spot")
        if kind == "object":
            (obj,) = args
            o = w.objects.get(obj)
            if o is None or o is w.held:
                return Stop(f"no object {obj} to go to")
            return Target(kind, args, o.pose)
        if kind == "pose":
            x, y, th = (float(a) for a in args)
            return Target(kind, args, Pose(x, y, th))
        raise UnknownOperation(f"unknown move target {op_text(spec)!r}")

    # --- poses and occupants --------------------------------------------------------
    def at(self, a: Pose, b: Pose, tol: float = POS_TOL) -> bool:
        """Within the presence sensors' tolerance of each other."""
        return math.hypot(a.x - b.x, a.y - b.y) <= tol and self.ang_ok(a, b)

    def ang_ok(self, a: Pose, b: Pose) -> bool:
        # symmetric shapes: boxes look the same turned by pi, circles always
        d = angle_diff(a.th, b.th)
        return d <= ANG_TOL or abs(d - math.pi) <= ANG_TOL

    def occupant(self, pose: Pose, tol: float = 0.005,
                 where: list[tuple[Obj, float, float]] | None = None) -> Obj | None:
        """The object (not held) whose centre is within `tol` of `pose`."""
        for o, x, y in where if where is not None else self.positions():
            if abs(x - pose.x) <= tol and abs(y - pose.y) <= tol and math.hypot(x - pose.x, y - pose.y) <= tol:
                return o
        return None

    def positions(self) -> list[tuple[Obj, float, float]]:
        """(object, x, y) of every object not held, read once."""
        out = []
        for o in self.w.objects.values():
            if o is not self.w.held:
                p = o.body.position
                out.append((o, p.x, p.y))
        return out

    @staticmethod
    def on_pallet(o: Obj, pp: Pose, size: tuple[float, float]) -> bool:
        """Does `o` lie on a pallet at `pp` (so that it rides along)?"""
        rel = pp.inverse().compose(o.pose)
        return abs(rel.x) <= size[0] / 2 and abs(rel.y) <= size[1] / 2 and o.z < 0.02

    def free_area(self, pallet: Pose, size: tuple[float, float], step: float = 0.005) -> Pose | None:
        """A pose on the pallet, off its stock slots, where the held part fits
        wholly on the pallet and touches nothing: the first of a grid, both
        orientations, nearest the pallet's centre first."""
        w = self.w
        if w.held is None:
            return None
        sh = w.held.part.shape
        wd, h = (sh.dims[0] * 2, sh.dims[0] * 2) if sh.kind == "circle" else (sh.dims[0], sh.dims[1])
        cands = []
        for th, (ex, ey) in ((0.0, (wd, h)), (math.pi / 2, (h, wd))):
            nx = int((size[0] - ex) / 2 / step)
            ny = int((size[1] - ey) / 2 / step)
            if nx < 0 or ny < 0:
                continue
            for i in range(-nx, nx + 1):
                for j in range(-ny, ny + 1):
                    cands.append((math.hypot(i, j), i * step, j * step, th))
        cands.sort()
        others = [(o.pose, o.part.shape) for o in w.objects.values() if o is not w.held and not o.in_chute]
        for _, dx, dy, th in cands:
            pose = pallet.compose(Pose(dx, dy, th))
            if not any(footprints_overlap(pose, sh, p, s) for p, s in others) and \
                    not any(footprints_overlap(pose, sh, Pose(*ob.body.position, ob.body.angle), box_shape(ob.size))
                            for ob in w.obstacles):
                return pose
        return None

    def footprint_clear(self, pose: Pose) -> bool:
        """Would the held load fit at `pose` on the table?"""
        w = self.w
        r = w.held.part.shape.half_extent() if w.held else 0.01
        for o in w.objects.values():
            if o is w.held:
                continue
            if math.hypot(o.pose.x - pose.x, o.pose.y - pose.y) < r + o.part.shape.half_extent():
                return False
        return True

    # --- seats of the product in the fixture -------------------------------------
    def seat_objects(self, tgt: Target) -> set[str]:
        """Names of the parts already seated where the target's mate rests on."""
        names = set()
        assert tgt.mate is not None and tgt.product is not None
        mates = self.w.layout.products[tgt.product]
        for base in tgt.mate.seats:
            o = self.seated_at(tgt, mates[base])
            if o:
                names.add(o.name)
        return names

    def seated_at(self, tgt: Target, m: MateSpec, include_held: bool = False) -> Obj | None:
        """The part of `m`'s type home at `m`'s pose and height, if any."""
        assert tgt.fixture_pose is not None
        want = tgt.fixture_pose.compose(m.rel)
        for o in self.w.objects.values():
            if (o.part.name == m.part and abs(o.z - m.z) < HOME_TOL and (include_held or o is not self.w.held)
                    and self.at(o.pose, want)):
                return o
        return None

    # --- what lies under the load --------------------------------------------------
    def grasp_candidate(self) -> Obj | None:
        """The topmost part whose footprint contains the fingertip axis."""
        tip = self.w.tip_pose
        best = None
        for o in self.w.objects.values():
            if o is self.w.held or o.in_chute:
                continue
            if any(s.point_query((tip.x, tip.y)).distance < 0 for s in o.shapes):
                if best is None or o.top > best.top:
                    best = o
        return best

    def support_under(self, o: Obj) -> float:
        """Height of the highest thing beneath `o`'s footprint (0 = table)."""
        z = 0.0
        for other in self.overlapping(o.shapes, exclude={o.name}):
            if isinstance(other, Obj) and other.top <= o.z + 1e-6:
                z = max(z, other.top)
        return z

    def overlapping(self, shapes: Sequence[pymunk.Shape], exclude: set[str]) -> list[Obj | Obstacle]:
        """Parts and obstacles whose footprints overlap `shapes` (not merely touch)."""
        w = self.w
        owners: dict[int, Obj | Obstacle] = {}
        for o in w.objects.values():
            for s in o.shapes:
                owners[id(s)] = o
        for ob in w.obstacles:
            owners[id(ob.shape)] = ob
        found: list[Obj | Obstacle] = []
        for s in shapes:
            old = s.filter
            s.filter = QUERY_FILTER
            try:
                hits = w.space.shape_query(s)
            finally:
                s.filter = old
            for h in hits:
                own = owners.get(id(h.shape))
                if own is None or (isinstance(own, Obj) and own.name in exclude):
                    continue
                if h.contact_point_set.points and all(abs(p.distance) < 2e-4 for p in h.contact_point_set.points):
                    continue   # merely touching edges (a shape wholly inside another reports a positive depth)
                a, b = world_convex(s), world_convex(h.shape)
                if a is not None and b is not None and convex_separation(a, b) > -2e-4:
                    continue   # apart, or merely touching, by the shapes' own geometry (Pymunk errs, see there)
                if own not in found:
                    found.append(own)
        return found


def world_convex(shape: pymunk.Shape) -> Convex | None:
    """A Pymunk circle or polygon in world coordinates (None for another kind)."""
    body = shape.body
    if isinstance(shape, pymunk.Circle):
        c = body.local_to_world(shape.offset)
        return ("circle", (c.x, c.y), shape.radius)
    if isinstance(shape, pymunk.Poly):
        return ("poly", [tuple(body.local_to_world(v)) for v in shape.get_vertices()], shape.radius)
    return None
