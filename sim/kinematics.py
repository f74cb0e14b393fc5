"""SCARA kinematics: forward, closed-form inverse with elbow choice, limits.

Joints: q1 shoulder, q2 elbow, q3 wrist. The tool heading is q1 + q2 + q3.
The vertical axis is handled elsewhere (discrete levels), so the arm here is
the planar 3R chain that matters for the top view.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

from .layout import ArmSpec, Pose

Elbow = Literal["left", "right"]
TAU = 2 * math.pi


class Unreachable(ValueError):
    """The pose lies outside the workspace or beyond the joint limits."""


def wrap(a: float) -> float:
    """Angle into (-pi, pi]."""
    a = math.fmod(a + math.pi, TAU)
    if a <= 0:
        a += TAU
    return a - math.pi


class ScaraKinematics:
    def __init__(self, arm: ArmSpec):
        self.arm = arm

    def fk(self, q: Sequence[float]) -> Pose:
        """Tool pose for joint angles q = (q1, q2, q3)."""
        bx, by = self.arm.base
        a1, a12 = q[0], q[0] + q[1]
        return Pose(bx + self.arm.l1 * math.cos(a1) + self.arm.l2 * math.cos(a12),
                    by + self.arm.l1 * math.sin(a1) + self.arm.l2 * math.sin(a12),
                    a12 + q[2])

    def elbow_point(self, q: Sequence[float]) -> tuple[float, float]:
        bx, by = self.arm.base
        return bx + self.arm.l1 * math.cos(q[0]), by + self.arm.l1 * math.sin(q[0])

    def within_limits(self, q: Sequence[float]) -> bool:
        return all(lo - 1e-9 <= v <= hi + 1e-9 for v, (lo, hi) in zip(q, self.arm.limits))

    def ik(self, pose: Pose, elbow: Elbow | None = None,
           near: Sequence[float] | None = None) -> tuple[float, float, float]:
        """Joint angles reaching `pose`.

        `elbow` forces a configuration ("left": q2 >= 0); with None the
        solution within limits closest to `near` (or "right" first) wins. The
        wrist angle is chosen among its 2*pi aliases within limits, closest to
        `near`, so that a move does not spin the wrist needlessly.
        """
        l1, l2 = self.arm.l1, self.arm.l2
        dx, dy = pose.x - self.arm.base[0], pose.y - self.arm.base[1]
        c2 = (dx * dx + dy * dy - l1 * l1 - l2 * l2) / (2 * l1 * l2)
        if c2 > 1 + 1e-12 or c2 < -1 - 1e-12:
            raise Unreachable(f"pose ({pose.x:.3f}, {pose.y:.3f}) is outside the arm's reach "
                              f"[{abs(l1 - l2):.3f}, {l1 + l2:.3f}] m")
        c2 = max(-1.0, min(1.0, c2))
        elbows: list[Elbow] = [elbow] if elbow else ["right", "left"]
        candidates = []
        for e in elbows:
            q2 = math.acos(c2) * (1 if e == "left" else -1)
            q1 = math.atan2(dy, dx) - math.atan2(l2 * math.sin(q2), l1 + l2 * math.cos(q2))
            q1 = wrap(q1)
            if not self.within_limits((q1, q2, 0.0)):
                continue
            q3 = self._wrist(pose.th - q1 - q2, near[2] if near is not None else 0.0)
            if q3 is not None:
                candidates.append((q1, q2, q3))
        if not candidates:
            raise Unreachable(f"pose ({pose.x:.3f}, {pose.y:.3f}, {pose.th:.2f}) violates the joint limits"
                              + (f" with the {elbow} elbow" if elbow else ""))
        if near is None:
            return candidates[0]
        return min(candidates, key=lambda q: sum(abs(a - b) for a, b in zip(q, near)))

    def _wrist(self, q3: float, near: float) -> float | None:
        lo, hi = self.arm.limits[2]
        base = q3 + TAU * round((near - q3) / TAU)
        options = [base + k * TAU for k in (0, -1, 1, -2, 2)]
        ok = [v for v in options if lo - 1e-9 <= v <= hi + 1e-9]
        return min(ok, key=lambda v: abs(v - near)) if ok else None

    def reachable(self, pose: Pose, elbow: Elbow | None = None) -> bool:
        try:
            self.ik(pose, elbow)
            return True
        except Unreachable:
            return False
