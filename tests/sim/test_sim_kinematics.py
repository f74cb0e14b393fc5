import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.sim.kinematics import ScaraKinematics, Unreachable
from recall.sim.layout import Pose


@pytest.fixture(scope="module")
def kin(layout):
    return ScaraKinematics(layout.arm)


@settings(max_examples=300, deadline=None)
@given(q1=st.floats(-2.9, 2.9), q2=st.floats(0.05, 2.5), q3=st.floats(-3.0, 3.0),
       elbow=st.sampled_from(["left", "right"]))
def test_ik_round_trip(layout, q1, q2, q3, elbow):
    kin = ScaraKinematics(layout.arm)
    if elbow == "right":
        q2 = -q2
    pose = kin.fk((q1, q2, q3))
    q = kin.ik(pose, elbow=elbow, near=(q1, q2, q3))
    back = kin.fk(q)
    assert math.hypot(back.x - pose.x, back.y - pose.y) < 1e-9
    assert abs(math.remainder(back.th - pose.th, 2 * math.pi)) < 1e-9
    assert kin.within_limits(q)
    assert (q[1] >= 0) == (elbow == "left")


def test_elbow_choice_gives_two_configurations(kin):
    pose = Pose(0.2, 0.15, 0.3)
    left, right = kin.ik(pose, "left"), kin.ik(pose, "right")
    assert left[1] > 0 > right[1]
    for q in (left, right):
        p = kin.fk(q)
        assert math.hypot(p.x - pose.x, p.y - pose.y) < 1e-9


@pytest.mark.parametrize("pose", [Pose(0.36, 0.0), Pose(0.0, -0.5), Pose(0.02, 0.01), Pose(0.0, 0.0)])
def test_unreachable_poses_rejected(kin, pose):
    with pytest.raises(Unreachable):
        kin.ik(pose)
    assert not kin.reachable(pose)


def test_joint_limits_reject_pose_behind_shoulder(kin):
    # straight behind the base needs q1 = pi, outside +-2.97 rad with a stretched arm
    with pytest.raises(Unreachable):
        kin.ik(Pose(-0.349, 0.0, 0.0))


def test_every_layout_pose_is_reachable(layout, kin):
    poses = list(layout.tool_places.values()) + [f.pose for f in layout.feeders.values()]
    for ps, pp in layout.pallet_systems.items():
        for pal in layout.pallets.values():
            poses += [pp.compose(s.rel) for s in pal.slots]
    for fx in layout.fixtures.values():
        for mates in layout.products.values():
            poses += [fx.pose.compose(m.rel) for m in mates.values()]
    poses += [Pose(x, y) for x, y in layout.table_spots.values()]
    for p in poses:
        assert kin.reachable(p), p
