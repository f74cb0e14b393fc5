"""The footprint queries of the cell trust the shapes' own geometry: Pymunk's
collision of a circle with a box reports a deep contact whenever the
circle's centre lies on the line of one of the box's edges, however far
along it. The third product's campaign met it (a fuse's disassembly whose
finger probe, on the line of the earth pin's edge 19 mm away, stopped on
the pin every time: 'too many failures in a row')."""
import math

import pymunk
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.sim.bodies import FINGER_PROBE_RADIUS
from recall.sim.cell import Cell
from recall.sim.geometry import convex_separation
from recall.sim.targets import world_convex


def probe_at(x: float, y: float) -> pymunk.Circle:
    body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
    body.position = (x, y)
    shape = pymunk.Circle(body, FINGER_PROBE_RADIUS)
    shape.cache_bb()
    return shape


def test_a_probe_on_the_line_of_a_box_edge_does_not_meet_the_box(layout):
    cell = Cell(layout, [], seed=0)
    w = cell.world
    pin = w.objects["p_o1"]                     # a lock pin, a 12 x 4 mm box, parked
    (shape,) = pin.shapes
    # a move leaves the broad phase bounds fattened along it (Chipmunk's
    # velocity-expanded tree leaves), as after a transfer in the cell
    pin.body.velocity = (5.0, 0.0)
    w.space.step(0.002)
    pin.body.velocity = (0.0, 0.0)
    xs = [v[0] for v in world_convex(shape)[1]]
    ys = [v[1] for v in world_convex(shape)[1]]
    # centred on the line of its bottom edge, 15 mm beyond its end: 11 mm clear
    probe = probe_at(max(xs) + 0.015, min(ys))
    assert pymunk.Circle.shapes_collide(probe, shape).points     # what Pymunk says, wrongly
    assert cell.targets.overlapping([probe], set()) == []
    # and a probe that does come down on it still finds it
    assert pin in cell.targets.overlapping([probe_at(max(xs) - 0.001, min(ys))], set())


def box(cx, cy, th, w, h):
    c, s = math.cos(th), math.sin(th)
    return [(cx + c * x - s * y, cy + s * x + c * y) for x, y in ((w / 2, h / 2), (-w / 2, h / 2),
                                                                 (-w / 2, -h / 2), (w / 2, -h / 2))]


coord = st.floats(-0.05, 0.05)
size = st.floats(0.002, 0.05)


@settings(max_examples=200, deadline=None)
@given(coord, coord, st.floats(-math.pi, math.pi), size, size, coord, coord, st.floats(0.001, 0.02))
def test_circle_box_separation_is_the_distance(bx, by, th, w, h, px, py, r):
    poly = box(bx, by, th, w, h)
    c, s = math.cos(th), math.sin(th)
    lx, ly = c * (px - bx) + s * (py - by), -s * (px - bx) + c * (py - by)
    dx, dy = abs(lx) - w / 2, abs(ly) - h / 2
    dist = math.hypot(max(dx, 0.0), max(dy, 0.0)) if dx > 0 or dy > 0 else max(dx, dy)
    assert math.isclose(convex_separation(("circle", (px, py), r), ("poly", poly, 0.0)), dist - r, abs_tol=1e-9)


@settings(max_examples=200, deadline=None)
@given(coord, coord, st.floats(-math.pi, math.pi), size, size, coord, coord, st.floats(-math.pi, math.pi), size, size)
def test_box_box_separation_has_the_sign_of_an_overlap(ax, ay, at, aw, ah, bx, by, bt, bw, bh):
    from recall.sim.geometry import footprints_overlap
    from recall.sim.layout import PartShape, Pose
    sep = convex_separation(("poly", box(ax, ay, at, aw, ah), 0.0), ("poly", box(bx, by, bt, bw, bh), 0.0))
    overlap = footprints_overlap(Pose(ax, ay, at), PartShape("box", (aw, ah), 0.01),
                                 Pose(bx, by, bt), PartShape("box", (bw, bh), 0.01), margin=0.0)
    if abs(sep) > 1e-9:
        assert (sep < 0) == overlap
