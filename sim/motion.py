"""Motions of the arm and of what it carries: planar transfers (with the slip
and collision faults that strike during them), the quill's vertical motion
against a reaction model, a dropped part sliding to rest, pallets conveyed.

A motion advances the world's clock step by step, so the wrist sensor samples
every contact along the way; it returns a Stop when the controller would.
"""
from __future__ import annotations

import math
from collections.abc import Callable

import pymunk

from .bodies import (
    CAT_PART,
    CONVEYOR_SPEED,
    DT,
    SEAT_FORCE,
    SETTLE_TIME,
    XY_STOP_FORCE,
    Z_STOP_FORCE,
    Obj,
    Pallet,
    Stop,
    shape_filter,
    table_friction,
)
from .faults import Fault
from .kinematics import Unreachable
from .layout import Pose
from .readings import Z_STIFFNESS
from .targets import Targets
from .world import World


class Motion:
    """Drives one world's arm, quill and conveyors."""

    def __init__(self, world: World, targets: Targets):
        self.w = world
        self.targets = targets

    # --- planar transfer ---------------------------------------------------------
    def move(self, tip: Pose) -> str | Stop:
        """Transfer the tip to `tip` at the transfer level along a smooth joint
        path; stops on the planar contact force limit (XY_STOP_FORCE)."""
        w = self.w
        if w.level != "up":
            w.in_position = False
            return Stop(f"interlock: transfer requested at level {w.level}")
        try:
            q1 = w.kin.ik(tip, near=w.q)
        except Unreachable as e:
            w.in_position = False
            return Stop(f"unreachable: {e}")
        q0 = w.q
        dq = [b - a for a, b in zip(q0, q1)]
        T = max(0.2, 1.5 * max(abs(d) / v for d, v in zip(dq, w.layout.arm.speeds)))
        n = max(1, math.ceil(T / DT))
        holding = w.held is not None
        slip_at = None
        slipped: Obj | None = None
        fault = w.armed("slip", w.slip_done) if holding else None
        if fault is not None:
            w.slip_done.add(w.task_index)
            slip_at = fault.at if fault.at is not None else w.rng.uniform(0.3, 0.7)
            slip_fault = fault
        fault = w.armed("collision", w.collision_done)
        intruder: Fault | None = None
        if fault is not None:
            w.collision_done.add(w.task_index)
            intruder = fault
            s = fault.at if fault.at is not None else w.rng.uniform(0.4, 0.7)
            qs = [a + d * (s * s * (3 - 2 * s)) for a, d in zip(q0, dq)]
            p = w.kin.fk(qs).compose(w.grasp_rel)
            w.add_obstacle(p.x, p.y, 0.03, 0.15, transient=True)
        stop: Stop | None = None
        for k in range(1, n + 1):
            s = k / n
            e = s * s * (3 - 2 * s)
            q = tuple(a + d * e for a, d in zip(q0, dq))
            tip_k = w.kin.fk(q)
            if slip_at is not None and s >= slip_at and w.held:
                slipped = w.held
                w.fired([slip_fault])
                self.slip()
                slip_at = None
            w.q = q  # type: ignore[assignment]
            fx, fy = w.step(tip_k)
            if math.hypot(fx, fy) > XY_STOP_FORCE:
                stop = Stop(f"protective stop: contact force {math.hypot(fx, fy):.0f} N")
                w.fired(w.obstacle_faults(tip_k.x, tip_k.y, 0.1) + ([intruder] if intruder else []))
                break
        w.wait(SETTLE_TIME)
        w.in_position = stop is None
        if stop:
            return stop
        if slipped is not None:
            self.come_to_rest(slipped)
        if holding and w.held is None:
            return Stop("grasp lost during transfer")
        return ""

    def slip(self) -> None:
        """The held part leaves the gripper with the gripper's velocity."""
        w = self.w
        o = w.held
        assert o is not None
        v = w.flange.velocity
        w.held = None
        w.grasp_rel = Pose(0.0, 0.0, 0.0)
        w.grasp_drop = 0.0
        o.body.body_type = pymunk.Body.DYNAMIC
        o.body.mass = o.part.mass
        sh = o.part.shape
        o.body.moment = (pymunk.moment_for_circle(o.part.mass, 0, sh.dims[0]) if sh.kind == "circle"
                         else pymunk.moment_for_box(o.part.mass, sh.dims[:2]))
        o.body.velocity = v
        o.body.velocity_func = table_friction
        for s in o.shapes:
            s.filter = shape_filter(CAT_PART)
        o.z = self.targets.support_under(o)

    def come_to_rest(self, o: Obj, limit: float = 1.0) -> None:
        """Let a dropped part slide to rest, then keep it there."""
        w = self.w
        for _ in range(round(limit / DT)):
            if o.body.velocity.length < 1e-3:
                break
            w.step()
        o.body.velocity = (0.0, 0.0)
        o.body.angular_velocity = 0.0
        o.body.body_type = pymunk.Body.KINEMATIC
        o.z = self.targets.support_under(o)

    # --- the quill -------------------------------------------------------------------
    def vertical(self, z_goal: float, speed: float,
                 obstacle_z: float | None, contact_xy: tuple[float, float] | None,
                 resist: Callable[[float], float] | None = None,
                 seat_z: float | None = None) -> tuple[float, bool]:
        """Move the quill to z_goal; returns (max reaction, reached).

        Reaction model: a stiff spring below `obstacle_z` (the height where the
        load or fingers meet something), a friction force `resist(z)` while
        inserting, and at `seat_z` the bottom of the seat, pressed to
        SEAT_FORCE. The motion stops at Z_STOP_FORCE.
        """
        w = self.w
        step = speed * DT
        peak = 0.0
        direction = -1 if z_goal < w.z else 1
        cx, cy = contact_xy if contact_xy else w.tip_pose[:2]
        while True:
            if direction < 0 and w.z <= z_goal + 1e-9:
                break
            if direction > 0 and w.z >= z_goal - 1e-9:
                break
            nz = w.z + direction * step
            nz = max(nz, z_goal) if direction < 0 else min(nz, z_goal)
            # load bottom height after this step
            bottom = nz - (w.grasp_drop if w.held else 0.0)
            f = 0.0
            if direction < 0 and obstacle_z is not None and bottom < obstacle_z:
                f = Z_STIFFNESS * (obstacle_z - bottom)
            elif resist is not None:
                f = resist(bottom)
            w.vertical = [((cx, cy, bottom), (0.0, 0.0, f))]
            if f > Z_STOP_FORCE:
                peak = max(peak, f)
                w.step()
                return peak, False
            w.z = nz
            if w.held:
                w.held.z = bottom
            peak = max(peak, f)
            w.step()
        if seat_z is not None:
            # press home: the force ramps against the seat's bottom
            for k in range(1, 6):
                f = SEAT_FORCE * k / 5
                w.vertical = [((cx, cy, w.z - w.grasp_drop), (0.0, 0.0, f))]
                peak = max(peak, f)
                w.step()
        w.vertical = []
        return peak, True

    # --- conveyors -------------------------------------------------------------------
    def convey(self, pal: Pallet, goal: Pose) -> None:
        """Carry a pallet, and the parts resting on it, to `goal`."""
        w = self.w
        start = Pose(pal.body.position.x, pal.body.position.y, pal.body.angle)
        riders = [o for o in w.objects.values()
                  if o is not w.held and o.body.body_type == pymunk.Body.KINEMATIC and
                  self.targets.on_pallet(o, start, pal.size)]
        rels = [(o, start.inverse().compose(o.pose)) for o in riders]
        dist = math.hypot(goal.x - start.x, goal.y - start.y)
        n = max(1, math.ceil(dist / CONVEYOR_SPEED / DT))
        for k in range(1, n + 1):
            s = k / n
            p = Pose(start.x + (goal.x - start.x) * s, start.y + (goal.y - start.y) * s,
                     start.th + (goal.th - start.th) * s)

            def move() -> None:
                w.drive(pal.body, p)
                for o, rel in rels:
                    w.drive(o.body, p.compose(rel))
            w.step(extra=move)
        for b in [pal.body] + [o.body for o, _ in rels]:
            b.velocity = (0.0, 0.0)
            b.angular_velocity = 0.0
