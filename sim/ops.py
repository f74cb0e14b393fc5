"""The elementary operations the cell's controller implements.

Each `op_*` returns "" or a status note when it completes, or a `Stop` whose
note says why the controller stopped (the Reading then has completed=False).
Preconditions that do not hold are stops, not exceptions: a supervisor that
asks for the wrong op in the wrong state must see a failure, as on a real
cell. Only an op the cell does not know, or a malformed one, raises
`UnknownOperation` (a kb bug). The sensors named are the presence record's
keys (see `sim.sensors`).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import pymunk

from .bodies import (
    CAT_PART,
    FEED_TIME,
    FINGER_PROBE_RADIUS,
    FLAW_SPREAD,
    GRASP_FRACTION,
    GRIP_TIME,
    HOME_TOL,
    MAINTENANCE_TIME,
    NO_COLLIDE,
    POS_TOL,
    PRESS_SPEED,
    TOOL_SEAT_Z,
    Z_STOP_FORCE,
    Obj,
    Obstacle,
    Stop,
    shape_filter,
)
from .faults import SELF
from .layout import Pose
from .motion import Motion
from .protocol import normalize_op
from .readings import Z_STIFFNESS
from .targets import Targets
from .world import World


class ElementaryOps:
    """The op handlers of one world, by name (`handlers`)."""

    def __init__(self, world: World, targets: Targets, motion: Motion):
        self.w = world
        self.targets = targets
        self.motion = motion
        self.handlers: dict[str, Callable[..., str | Stop]] = {
            "move_above": self.op_move_above, "move_to": self.op_move_to, "descend": self.op_descend,
            "ascend": self.op_ascend, "press": self.op_press, "grip": self.op_grip,
            "release": self.op_release, "attach_tool": self.op_attach_tool,
            "detach_tool": self.op_detach_tool, "feed": self.op_feed, "pallet_in": self.op_pallet_in,
            "pallet_out": self.op_pallet_out, "set_fixture": self.op_set_fixture,
            "clear_jam": self.op_clear_jam, "refill": self.op_refill, "repair_tool": self.op_repair_tool,
            "remove_foreign_object": self.op_remove_foreign_object}

    # --- motions -------------------------------------------------------------
    def op_move_above(self, spec: Any) -> str | Stop:
        """Transfer the load above a named place, e.g. ('mate', product, comp).

        Needs the quill up. The place becomes the target that descend, press
        and detach_tool act on. Shows in_position (false after any stop);
        gripper_holding goes false if the part slips. Stops when the spec
        cannot be resolved now (no such place, pallet not presented, no free
        slot or spot), on the level interlock, when unreachable, on a
        protective stop (planar contact force above XY_STOP_FORCE) and when
        the grasp is lost on the way. An unknown kind of spec raises
        UnknownOperation."""
        w = self.w
        spec = normalize_op(spec)
        tgt = self.targets.resolve(spec)
        if isinstance(tgt, Stop):
            w.target = None
            return tgt
        tip = tgt.pose.compose(w.grasp_rel.inverse()) if w.held else tgt.pose
        res = self.motion.move(tip)
        w.target = tgt if not isinstance(res, Stop) else None
        return res

    def op_move_to(self, x: float, y: float, th: float = 0.0) -> str | Stop:
        """Transfer the tip to a pose (no target: nothing to descend onto).
        Preconditions, sensors and stops as for move_above's transfer."""
        self.w.target = None
        return self.motion.move(Pose(float(x), float(y), float(th)))

    def op_descend(self) -> str | Stop:
        """Lower the quill from the transfer level.

        Needs the quill up (else it stops at once). Goes down to: the entry
        of the target mate's seat with a part held for a mate; onto the
        support beneath otherwise with a part held; the tool-seat height
        over a tool place; a part's grasp height over a part; else near the
        table. Shows level=down (even after a stop), quill_z, in_position.
        Stops when the vertical reaction exceeds Z_STOP_FORCE: something
        under the load or fingers stands higher than the goal."""
        w, tg = self.w, self.targets
        if w.level != "up":
            return Stop(f"already at level {w.level}")
        tgt = w.target
        w.set_level("down")
        exclude: set[str] = set()
        if w.held:
            exclude.add(w.held.name)
            if tgt and tgt.mate:
                bottom_goal = tgt.mate.z + tgt.mate.depth
                exclude |= tg.seat_objects(tgt)
            else:
                bottom_goal = 0.0
            z_goal = bottom_goal + w.grasp_drop
            probe = w.held.shapes
        else:
            under = tg.grasp_candidate()
            if tgt and tgt.kind == "tool_place":
                z_goal = TOOL_SEAT_Z
            elif under is not None:
                z_goal = under.z + GRASP_FRACTION * under.part.shape.height
                exclude.add(under.name)
            else:
                z_goal = 0.01
            probe = [pymunk.Circle(w.flange, FINGER_PROBE_RADIUS)]
        blockers = [b for b in tg.overlapping(probe, exclude)
                    if (b.top if isinstance(b, Obj) else b.height) > z_goal - (w.grasp_drop if w.held else 0.0) + 1e-6]
        obstacle_z = None
        contact = None
        if blockers:
            top = max(b.top if isinstance(b, Obj) else b.height for b in blockers)
            obstacle_z = top
            b0 = blockers[0]
            contact = (b0.pose.x, b0.pose.y) if isinstance(b0, Obj) else tuple(b0.body.position)
            for b in blockers:
                if isinstance(b, Obstacle) and not b.transient:
                    w.fired(w.obstacle_faults(*b.body.position))
        if w.held and not (tgt and tgt.mate) and obstacle_z is None:
            obstacle_z = bottom_goal + 0.0005   # touch down on the support
        peak, reached = self.motion.vertical(z_goal, w.layout.arm.vertical_speed, obstacle_z, contact)
        w.in_position = reached
        if not reached:
            return Stop(f"descent stopped at z={w.z:.3f} m: reaction {peak:.0f} N")
        return ""

    def _flaw_point(self, pose: Pose, rel: tuple[float, float], spread: float) -> tuple[float, float]:
        """A point within `spread` of `rel` (in the frame of `pose`), in the world."""
        rng = self.w.rng
        r = spread * math.sqrt(rng.random())
        a = rng.uniform(0, 2 * math.pi)
        p = pose.compose(Pose(rel[0] + r * math.cos(a), rel[1] + r * math.sin(a), 0.0))
        return (p.x, p.y)

    def op_press(self) -> str | Stop:
        """Insert the held part into the target mate, then press it home.

        Needs the quill down (after descend) holding a part, the last
        move_above to a mate. Goes to level=pressing at PRESS_SPEED against
        the part's insertion friction, then ramps to SEAT_FORCE at the seat's
        bottom. Shows mates[comp] true once home (the part still held),
        in_position, quill_z. Stops if the preconditions fail; and "short of
        depth" when the reaction exceeds Z_STOP_FORCE: at the seat's entry
        when misaligned or the wrong part type, or when the part itself is
        out of tolerance; halfway down, off-centre, when a seat it bears on
        is flawed."""
        w = self.w
        tgt = w.target
        if w.level != "down" or not w.held or not tgt or not tgt.mate:
            return Stop("press needs a held part lowered onto a mate pose")
        m = tgt.mate
        assert tgt.product is not None
        w.set_level("pressing")
        aligned = self.targets.at(w.held.pose, tgt.pose, POS_TOL) and w.held.part.name == m.part
        stop_z: float | None = None
        offset = (tgt.pose.x, tgt.pose.y)
        if not aligned:
            stop_z = m.z + m.depth - 0.0005
        else:
            w.bind_flaws(w.held, m.comp)
            if SELF in w.held.flaws:
                # out of tolerance: it jams at the entry of its seat, all round
                stop_z = m.z + m.depth * w.rng.uniform(0.8, 0.92)
                w.fired(f for f in w.faults if f.kind == "defective" and f.seat == SELF
                        and f.target in (w.held.name, m.comp))
                offset = self._flaw_point(tgt.pose, (0.0, 0.0), FLAW_SPREAD / 3)
            else:
                mates = w.layout.products[tgt.product]
                for base in m.seats:
                    o = self.targets.seated_at(tgt, mates[base])
                    if o is not None and ("*" in o.flaws or m.comp in o.flaws):
                        # the flaw sits where the part bears on that seat: an
                        # off-centre reaction at a height of the flaw's
                        stop_z = m.z + m.depth * w.rng.uniform(0.35, 0.65)
                        # the quill goes on into the contact until the stop
                        # force: in a shallow mate that must not take the part
                        # home, where the mate sensor would read it seated
                        overrun = (Z_STOP_FORCE - w.held.part.insertion_force) / Z_STIFFNESS
                        stop_z = max(stop_z, m.z + overrun + 2 * HOME_TOL)
                        w.fired(f for f in w.faults if f.kind == "defective" and f.target in (o.name, base)
                                and f.seat in (None, m.comp))
                        offset = self._flaw_point(tgt.pose, m.contact(base), FLAW_SPREAD)
                        break
        f_ins = w.held.part.insertion_force

        def resist(bottom: float) -> float:
            if stop_z is not None and bottom < stop_z:
                return Z_STIFFNESS * (stop_z - bottom) + f_ins
            return f_ins

        peak, reached = self.motion.vertical(m.z + w.grasp_drop, PRESS_SPEED, None, offset, resist, seat_z=m.z)
        w.in_position = reached
        if not reached:
            return Stop(f"insertion stopped {1000 * (w.z - w.grasp_drop - m.z):.1f} mm short "
                        f"of depth: reaction {peak:.0f} N")
        return ""

    def op_ascend(self) -> str | Stop:
        """Raise the quill to the transfer level (a no-op when already up).

        No preconditions; it withdraws a jammed insertion too (the held part
        comes out with it). Shows level=up, quill_z, in_position. Never
        stops."""
        w = self.w
        if w.level == "up":
            w.in_position = True     # the quill is where an ascent takes it
            return ""
        w.vertical = []
        w.set_level("up")
        _, w.in_position = self.motion.vertical(w.layout.arm.z_up, w.layout.arm.vertical_speed, None, None)
        return ""

    # --- gripper and tools ---------------------------------------------------
    def op_grip(self, expected: str | None = None) -> str | Stop:
        """Close the jaws (GRIP_TIME) on the part under the fingers.

        Needs a tool, an empty gripper and the quill lowered to the part's
        grasp height (within 3 mm), the part of a type the tool grasps.
        Shows gripper_holding. Stops without a tool, when already holding,
        when the jaws do not close (a broken tool) and when they close on
        nothing. Gripping another part than `expected` completes, with a
        note saying so (the supervisor's monitor judges)."""
        w = self.w
        if w.tool is None:
            w.wait(GRIP_TIME)
            return Stop("no tool attached")
        if w.held:
            w.wait(GRIP_TIME)
            return Stop("gripper already closed on a part")
        broken = any(f.kind == "toolbreak" and f.target == w.tool.name for f in w.faults)
        cand = self.targets.grasp_candidate() if w.level != "up" else None
        if cand is not None and abs(w.z - (cand.z + GRASP_FRACTION * cand.part.shape.height)) > 0.003:
            cand = None
        w.wait(GRIP_TIME)
        if broken:
            w.fired(f for f in w.faults if f.kind == "toolbreak" and f.target == w.tool.name)
            return Stop("jaws did not close")
        if cand is None or cand.part.name not in w.tool.grasps:
            return Stop("jaws closed on nothing")
        w.held = cand
        w.grasp_rel = w.tip_pose.inverse().compose(cand.pose)
        w.grasp_drop = w.z - cand.z
        cand.body.body_type = pymunk.Body.KINEMATIC
        w.set_level(w.level)
        w.wait(0.02)
        note = f"holding a {cand.part.name}"
        return note if expected in (None, cand.name) else note + f" (expected {expected})"

    def op_release(self) -> str | Stop:
        """Open the jaws (GRIP_TIME); the part rests on what lies beneath it
        (or stays in the mate it was pressed into). Shows gripper_holding
        false. Stops when nothing is held."""
        w = self.w
        if not w.held:
            w.wait(GRIP_TIME)
            return Stop("nothing to release")
        o = w.held
        w.held = None
        w.grasp_rel = Pose(0.0, 0.0, 0.0)
        w.grasp_drop = 0.0
        for s in o.shapes:
            s.filter = shape_filter(CAT_PART)
        o.body.velocity = (0.0, 0.0)
        o.body.angular_velocity = 0.0
        tgt = w.target
        if not (tgt and tgt.mate and w.level == "pressing"):
            o.z = self.targets.support_under(o)
        w.wait(GRIP_TIME)
        return ""

    def op_attach_tool(self, expected: str | None = None) -> str | Stop:
        """Lock the tool changer (0.4 s) onto the tool under the flange.

        Needs no tool mounted and the quill lowered over a tool (within
        POS_TOL, aligned). Shows tool, tool_places[tp] false. Stops when a
        tool is already locked, the quill is up, or no tool is there.
        Attaching another tool than `expected` completes with a note."""
        w = self.w
        w.wait(0.4)
        if w.tool:
            return Stop("tool changer already locked")
        if w.level == "up":
            return Stop("tool changer not engaged: quill is up")
        tip = w.tip_pose
        for t in w.tools.values():
            p = t.body.position
            near = math.hypot(p.x - tip.x, p.y - tip.y) <= POS_TOL
            if near and self.targets.ang_ok(Pose(p.x, p.y, t.body.angle), tip):
                w.tool = t
                w.set_level(w.level)
                return "" if expected in (None, t.name) else f"attached {t.name} (expected {expected})"
        return Stop("tool changer found no tool")

    def op_detach_tool(self) -> str | Stop:
        """Unlock the tool changer (0.4 s), leaving the tool in its place.

        Needs a tool mounted, the quill lowered, the last move_above to a
        tool place that no other tool occupies. Shows tool=None,
        tool_places[tp] true. Stops otherwise."""
        w = self.w
        w.wait(0.4)
        if not w.tool:
            return Stop("no tool attached")
        tgt = w.target
        if w.level == "up" or not tgt or tgt.kind != "tool_place":
            return Stop("tool can only be detached in a tool place")
        place = w.layout.tool_places[tgt.args[0]]
        for t in w.tools.values():
            if t is not w.tool and math.hypot(t.body.position.x - place.x, t.body.position.y - place.y) < 0.01:
                return Stop("tool place is occupied")
        t = w.tool
        w.tool = None
        t.shape.filter = NO_COLLIDE
        t.body.velocity = (0.0, 0.0)
        t.body.angular_velocity = 0.0
        return ""

    # --- cell devices ---------------------------------------------------------------
    def op_feed(self, feeder: str, obj: str, part: str | None = None) -> str | Stop:
        """The feeder delivers one part (FEED_TIME), which is named `obj` from
        now on (its type is the feeder's; `part` is the caller's belief).

        Needs a known feeder and an unused name (else it stops at once).
        Shows feeders[f].slot true; feeders[f].chute true on a jam. Stops
        when the stock is empty, and when the chute is jammed or the slot
        still busy: the part then sticks in the chute."""
        w = self.w
        spec = w.layout.feeders.get(feeder)
        if spec is None:
            return Stop(f"no feeder {feeder}")
        if obj in w.objects:
            return Stop(f"object name {obj} already in use")
        w.wait(FEED_TIME)
        if w.feeder_stock[feeder] <= 0:
            w.fired(f for f in w.faults if f.kind == "empty" and f.target == feeder)
            return Stop("no part reached the feeder slot")
        jammed = any(f.kind == "jam" and f.target == feeder for f in w.faults)
        slot_busy = self.targets.occupant(spec.pose) is not None
        w.feeder_stock[feeder] -= 1
        if jammed or slot_busy:
            w.fired(f for f in w.faults if f.kind == "jam" and f.target == feeder)
            o = w.spawn(obj, spec.part, spec.pose.compose(Pose(-0.09, 0.0, 0.0)), 0.0)
            o.in_chute = feeder
            return Stop("no part reached the feeder slot")
        w.spawn(obj, spec.part, spec.pose, 0.0)
        return ""

    def op_pallet_in(self, pal: str, system: str) -> str | Stop:
        """Convey a parked pallet, with its parts, into a pallet system.

        Shows pallet_systems[system] = pal and its pallet_slots. Stops for an
        unknown pallet or system, a pallet already presented, and (after
        0.5 s) a system already holding another pallet."""
        w = self.w
        p = w.pallets.get(pal)
        if p is None or system not in w.layout.pallet_systems:
            return Stop(f"no pallet {pal} or pallet system {system}")
        if p.at is not None:
            return Stop(f"{pal} is already presented")
        if any(q.at == system for q in w.pallets.values()):
            w.wait(0.5)
            return Stop(f"{system} slot is occupied")
        self.motion.convey(p, w.layout.pallet_systems[system])
        p.at = system
        return ""

    def op_pallet_out(self, pal: str, system: str) -> str | Stop:
        """Convey a presented pallet back to its park. Shows
        pallet_systems[system] None. Stops (after 0.5 s) if `pal` is not in
        `system`."""
        w = self.w
        p = w.pallets.get(pal)
        if p is None or p.at != system:
            w.wait(0.5)
            return Stop(f"{pal} is not in {system}")
        self.motion.convey(p, w.layout.pallets[pal].park)
        p.at = None
        return ""

    def op_set_fixture(self, fixture: str, product: str) -> str | Stop:
        """Set a fixture up for a product (1 s). Shows fixtures[f] = product and
        a mates entry per component. Stops for an unknown fixture or product."""
        w = self.w
        if fixture not in w.fixture_product or product not in w.layout.products:
            return Stop(f"no fixture {fixture} or product {product}")
        w.wait(1.0)
        w.fixture_product[fixture] = product
        return ""

    # --- maintenance (a person or a service device) --------------------------------
    def op_clear_jam(self, feeder: str) -> str | Stop:
        """The chute is cleared (MAINTENANCE_TIME): what is stuck in it is taken
        away, parts arrive again. Shows feeders[f].chute false. Stops only
        for an unknown feeder."""
        w = self.w
        if feeder not in w.layout.feeders:
            return Stop(f"no feeder {feeder}")
        w.wait(MAINTENANCE_TIME)
        for o in [o for o in w.objects.values() if o.in_chute == feeder]:
            w.take_away(o)
        w.faults = [f for f in w.faults if not (f.kind == "jam" and f.target == feeder)]
        return ""

    def op_refill(self, feeder: str) -> str | Stop:
        """The feeder's stock is refilled (MAINTENANCE_TIME). No sensor shows
        the stock; the next feed does. Stops only for an unknown feeder."""
        w = self.w
        spec = w.layout.feeders.get(feeder)
        if spec is None:
            return Stop(f"no feeder {feeder}")
        w.wait(MAINTENANCE_TIME)
        w.faults = [f for f in w.faults if not (f.kind == "empty" and f.target == feeder)]
        w.feeder_stock[feeder] = spec.stock
        return ""

    def op_repair_tool(self, tool: str) -> str | Stop:
        """The gripper is replaced (MAINTENANCE_TIME): it closes again. Stops
        only for an unknown tool."""
        w = self.w
        if tool not in w.tools:
            return Stop(f"no tool {tool}")
        w.wait(MAINTENANCE_TIME)
        w.faults = [f for f in w.faults if not (f.kind == "toolbreak" and f.target == tool)]
        return ""

    def op_remove_foreign_object(self) -> str | Stop:
        """The table is cleared of foreign objects (a person looks over the work
        area, not only where the arm stopped: the arm may have moved since).
        Takes MAINTENANCE_TIME; never stops; the note counts what was removed."""
        w = self.w
        w.wait(MAINTENANCE_TIME)
        near = list(w.obstacles)
        for ob in near:
            w.space.remove(ob.body, ob.shape)
            w.obstacles.remove(ob)
        return f"removed {len(near)} foreign object(s)"
