"""Footprint overlap (where a part fits on a pallet): symmetric, and in
agreement with sampling the two shapes' areas."""
import math

from hypothesis import given, settings
from hypothesis import strategies as st

from recall.sim.cell import footprints_overlap
from recall.sim.layout import PartShape, Pose

shapes = st.one_of(
    st.builds(lambda r: PartShape("circle", (r,), 0.01), st.floats(0.002, 0.03)),
    st.builds(lambda a, b: PartShape("box", (a, b), 0.01), st.floats(0.004, 0.11), st.floats(0.004, 0.07)))
poses = st.builds(Pose, st.floats(-0.1, 0.1), st.floats(-0.1, 0.1), st.floats(-math.pi, math.pi))


def inside(p: Pose, s: PartShape, x: float, y: float, shrink: float = 0.0) -> bool:
    rel = p.inverse().compose(Pose(x, y, 0.0))
    if s.kind == "circle":
        return math.hypot(rel.x, rel.y) < s.dims[0] - shrink
    return abs(rel.x) < s.dims[0] / 2 - shrink and abs(rel.y) < s.dims[1] / 2 - shrink


@settings(max_examples=150, deadline=None)
@given(poses, shapes, poses, shapes)
def test_overlap_is_symmetric(pa, a, pb, b):
    assert footprints_overlap(pa, a, pb, b) == footprints_overlap(pb, b, pa, a)


@settings(max_examples=150, deadline=None)
@given(poses, shapes, poses, shapes)
def test_a_shared_point_means_overlap(pa, a, pb, b):
    # sample the first footprint; a point well inside both shapes is an overlap
    ext = a.dims[0] if a.kind == "circle" else max(a.dims)
    n = 12
    for i in range(n + 1):
        for j in range(n + 1):
            x = pa.x + (i / n - 0.5) * 2 * ext
            y = pa.y + (j / n - 0.5) * 2 * ext
            if inside(pa, a, x, y, 1e-4) and inside(pb, b, x, y, 1e-4):
                assert footprints_overlap(pa, a, pb, b, margin=0.0)
                return


def test_far_apart_do_not_overlap():
    box = PartShape("box", (0.03, 0.014), 0.01)
    assert not footprints_overlap(Pose(0, 0, 0), box, Pose(0.2, 0, 0), box)
    assert footprints_overlap(Pose(0, 0, 0), box, Pose(0.02, 0, math.pi / 2), box)
