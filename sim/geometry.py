"""Planar geometry of footprints and angles, free of Pymunk.

The cell asks these questions where Pymunk's own queries do not fit: a
candidate pose for a part that is not in the space yet, or poses compared
with a tolerance that ignores a shape's symmetry.
"""
from __future__ import annotations

import math
from typing import Any

from .layout import PartShape, Pose


def angle_diff(a: float, b: float) -> float:
    """|a - b| wrapped to [0, pi]."""
    return abs(math.remainder(a - b, 2 * math.pi))


def box_shape(side: float) -> PartShape:
    """The footprint of a square obstacle of this side."""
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


#   A convex shape in world coordinates: ("circle", (x, y), r) or
#   ("poly", [(x, y), ...], r), r the rounding radius (0 for a plain box).
Convex = tuple[str, Any, float]


def convex_separation(a: Convex, b: Convex) -> float:
    """The signed separation of two convex shapes: their distance when apart
    (> 0), minus a penetration depth when they overlap (< 0); for two
    polygons, the largest separation along their edge normals (the sign is
    exact, the size a lower bound of the distance). Computed from the
    vertices alone: Pymunk's collision of a circle with a box reports a deep
    contact, wrongly, whenever the circle's centre lies on the line of one of
    the box's edges, however far along it (the cell's descents stopped on
    parts centimetres away)."""
    (ka, ga, ra), (kb, gb, rb) = a, b
    if ka == "circle" and kb == "circle":
        return math.hypot(ga[0] - gb[0], ga[1] - gb[1]) - ra - rb
    if ka == "circle":
        (ka, ga, ra), (kb, gb, rb) = b, a
    if kb == "circle":
        return _point_polygon_distance(gb, ga) - ra - rb
    return max(_axis_separation(ga, gb), _axis_separation(gb, ga)) - ra - rb


def _point_polygon_distance(p: tuple[float, float], poly: list[tuple[float, float]]) -> float:
    """Distance from p to a convex polygon's boundary, negative inside."""
    best, inside = math.inf, True
    n = len(poly)
    area = sum(poly[i][0] * poly[(i + 1) % n][1] - poly[(i + 1) % n][0] * poly[i][1] for i in range(n))
    sign = 1.0 if area >= 0 else -1.0
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        ex, ey = x2 - x1, y2 - y1
        if sign * (ex * (p[1] - y1) - ey * (p[0] - x1)) < 0:
            inside = False
        L2 = ex * ex + ey * ey
        t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((p[0] - x1) * ex + (p[1] - y1) * ey) / L2))
        best = min(best, math.hypot(p[0] - (x1 + t * ex), p[1] - (y1 + t * ey)))
    return -best if inside else best


def _axis_separation(a: list[tuple[float, float]], b: list[tuple[float, float]]) -> float:
    """The largest gap between the projections of two convex polygons on
    the edge normals of `a` (negative: they overlap along every one)."""
    best = -math.inf
    n = len(a)
    for i in range(n):
        (x1, y1), (x2, y2) = a[i], a[(i + 1) % n]
        nx, ny = y2 - y1, x1 - x2
        L = math.hypot(nx, ny)
        if L == 0:
            continue
        nx, ny = nx / L, ny / L
        pa = [x * nx + y * ny for x, y in a]
        pb = [x * nx + y * ny for x, y in b]
        best = max(best, min(pb) - max(pa), min(pa) - max(pb))
    return best
