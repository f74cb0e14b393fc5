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
