"""Fault specifications: parsing and validation.

Faults are ground truth known only to the simulator; the supervisor must infer
them from sensor readings. Every fault is deterministic given the seed.

Syntax (one spec per --fault):
  defective:OBJ[@COMP]   OBJ (an object, or the component it comes to
                         represent) has a flaw at the seat of COMP; without
                         @COMP all its seats are flawed.  e.g. defective:sp1@cb1
  defective:OBJ@self     OBJ itself is out of tolerance: it jams at the
                         entry of its own mate
  obstacle:X,Y[,size=S][,h=H]
                         unknown box of side S (0.03 m) and height H (0.15 m,
                         taller than the raised gripper) at (X, Y)
  collision:op=N[,at=F]  during task operation N (1-based), something enters
                         the path of its transfer at fraction F (0.4..0.7 by
                         the seed) and withdraws after the protective stop
  slip:op=N[,at=F]       the part held slips out of the gripper during the
                         transfer of task operation N
  toolbreak:TOOL         the gripper TOOL does not close
  jam:FEEDER             FEEDER's chute is jammed: parts do not arrive
  empty:FEEDER           FEEDER's stock is empty
"""
from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass

FAULT_HELP = __doc__.split("Syntax (one spec per --fault):\n", 1)[1]
KINDS = ("defective", "obstacle", "collision", "slip", "toolbreak", "jam", "empty")
SELF = "self"               # the seat name of a part that is itself defective
MAX_OBSTACLE_SIZE = 0.2     # m: a box larger than this is no unknown object but a wall
MAX_OBSTACLE_HEIGHT = 1.0   # m

_NAME = r"[a-z][A-Za-z0-9_#]*"


class FaultSpecError(ValueError):
    """A --fault specification that cannot be understood."""


@dataclass(frozen=True)
class Fault:
    kind: str
    target: str = ""          # object/component, tool or feeder
    seat: str | None = None   # defective: the component whose seat is flawed, or SELF
    x: float = 0.0
    y: float = 0.0
    size: float = 0.03
    height: float = 0.15
    op: int = 0               # task-op index (1-based) for collision/slip
    at: float | None = None   # collision/slip: fraction of the transfer (None: by the seed)

    def spec(self) -> str:
        if self.kind == "defective":
            return f"defective:{self.target}" + (f"@{self.seat}" if self.seat else "")
        if self.kind == "obstacle":
            return f"obstacle:{self.x:g},{self.y:g},size={self.size:g},h={self.height:g}"
        if self.kind in ("collision", "slip"):
            return f"{self.kind}:op={self.op}" + (f",at={self.at:g}" if self.at is not None else "")
        return f"{self.kind}:{self.target}"


def _float(text: str, spec: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise FaultSpecError(f"fault {spec!r}: {what} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise FaultSpecError(f"fault {spec!r}: {what} must be a finite number, got {text!r}")
    return v


def parse_fault(spec: str) -> Fault:
    """Parse one spec; raise FaultSpecError with a message naming the problem."""
    s = spec.strip()
    kind, sep, rest = s.partition(":")
    if not sep or not rest:
        raise FaultSpecError(f"fault {spec!r}: expected KIND:ARGS, e.g. defective:sp1@cb1 "
                             f"(kinds: {' '.join(KINDS)})")
    if kind == "defective":
        m = re.fullmatch(rf"({_NAME})(?:@({_NAME}))?", rest)
        if not m:
            raise FaultSpecError(f"fault {spec!r}: expected defective:OBJ or defective:OBJ@COMP")
        return Fault("defective", m.group(1), m.group(2))
    if kind == "obstacle":
        parts = [p.strip() for p in rest.split(",")]
        if len(parts) < 2:
            raise FaultSpecError(f"fault {spec!r}: expected obstacle:X,Y[,size=S][,h=H]")
        x = _float(parts[0], spec, "X")
        y = _float(parts[1], spec, "Y")
        opts = {"size": 0.03, "h": 0.15}
        limits = {"size": MAX_OBSTACLE_SIZE, "h": MAX_OBSTACLE_HEIGHT}
        for p in parts[2:]:
            key, eq, val = p.partition("=")
            if not eq or key not in opts:
                raise FaultSpecError(f"fault {spec!r}: unknown obstacle option {p!r} (size=S, h=H)")
            opts[key] = _float(val, spec, key)
            if not 0 < opts[key] <= limits[key]:
                raise FaultSpecError(f"fault {spec!r}: {key} must be positive and at most {limits[key]:g} m")
        return Fault("obstacle", x=x, y=y, size=opts["size"], height=opts["h"])
    if kind in ("collision", "slip"):
        m = re.fullmatch(r"op=(\d+)(?:,at=([^,]+))?", rest)
        if not m or int(m.group(1)) < 1:
            raise FaultSpecError(f"fault {spec!r}: expected {kind}:op=N[,at=F] with N >= 1 (a task-op number)")
        at = None
        if m.group(2) is not None:
            at = _float(m.group(2), spec, "at")
            if not 0.05 <= at <= 0.95:
                raise FaultSpecError(f"fault {spec!r}: at must lie in 0.05..0.95 (a fraction of the transfer)")
        return Fault(kind, op=int(m.group(1)), at=at)
    if kind in ("toolbreak", "jam", "empty"):
        if not re.fullmatch(_NAME, rest):
            raise FaultSpecError(f"fault {spec!r}: expected {kind}:NAME")
        return Fault(kind, rest)
    raise FaultSpecError(f"fault {spec!r}: unknown kind {kind!r} (kinds: {' '.join(KINDS)})")


def parse_faults(specs: Iterable[str]) -> list[Fault]:
    return [parse_fault(s) for s in specs]


def validate(faults: Iterable[Fault], tools: Iterable[str], feeders: Iterable[str],
             table: tuple[float, float, float, float] | None = None,
             objects: Iterable[str] | None = None, components: Iterable[str] | None = None) -> None:
    """Reject faults naming what the cell does not have.

    `objects` are the object names a run may see (pallet stock, the names a
    plan feeds); `components` the product's components. When either is None
    defective faults are not checked against it (a cell built before the plan
    is known)."""
    tools, feeders = set(tools), set(feeders)
    objs = set(objects) if objects is not None else None
    comps = set(components) if components is not None else None
    for f in faults:
        if f.kind == "toolbreak" and f.target not in tools:
            raise FaultSpecError(f"fault {f.spec()!r}: no tool {f.target!r} (tools: {', '.join(sorted(tools))})")
        if f.kind in ("jam", "empty") and f.target not in feeders:
            raise FaultSpecError(f"fault {f.spec()!r}: no feeder {f.target!r} "
                                 f"(feeders: {', '.join(sorted(feeders))})")
        if f.kind == "obstacle" and table is not None:
            x0, y0, x1, y1 = table
            if not (x0 <= f.x <= x1 and y0 <= f.y <= y1):
                raise FaultSpecError(f"fault {f.spec()!r}: ({f.x:g}, {f.y:g}) is off the table "
                                     f"({x0:g}..{x1:g} x {y0:g}..{y1:g})")
        if f.kind == "defective":
            if objs is not None and comps is not None and f.target not in objs | comps:
                raise FaultSpecError(f"fault {f.spec()!r}: no object or component {f.target!r} "
                                     f"(components: {', '.join(sorted(comps))})")
            if comps is not None and f.seat not in (None, SELF) and f.seat not in comps:
                raise FaultSpecError(f"fault {f.spec()!r}: no component {f.seat!r} to be seated "
                                     f"(components: {', '.join(sorted(comps))}, or self)")


def check_product(faults: Iterable[Fault], layout: object, product: str) -> None:
    """Reject faults that can never fire while `product` is assembled: the
    tool none of its part types uses, the feeder of no part type of it, an
    object of the stock of another product's part types, and a defective
    seat no component of it bears on (COMP does not sit on OBJ's component
    or on a component of OBJ's part type; OBJ without @COMP: nothing sits on
    it). `layout` is a sim.layout.CellLayout; names it does not know (the
    new objects a plan names) are left alone."""
    mates = layout.products[product]                 # type: ignore[attr-defined]
    parts = {m.part for m in mates.values()}
    stock = {slot.name: slot.part for pal in layout.pallets.values() for slot in pal.slots}  # type: ignore
    tools = layout.tools                             # type: ignore[attr-defined]
    feeders = layout.feeders                         # type: ignore[attr-defined]
    names = ", ".join(sorted(parts))
    for f in faults:
        why = None
        if f.kind == "toolbreak" and f.target in tools and not tools[f.target].grasps & parts:
            why = f"{product} has no part {f.target} grips (its parts: {names})"
        elif f.kind in ("jam", "empty") and f.target in feeders and feeders[f.target].part not in parts:
            why = f"{f.target} feeds {feeders[f.target].part}, no part of {product} (its parts: {names})"
        elif f.kind == "defective":
            if f.target in stock and stock[f.target] not in parts:
                why = f"{f.target} is a {stock[f.target]}, no part of {product} (its parts: {names})"
            elif f.seat != SELF and (f.target in mates or f.target in stock):
                bases = {f.target} if f.target in mates else {c for c, m in mates.items()
                                                               if m.part == stock[f.target]}
                on = sorted(c for c, m in mates.items() if bases & set(m.seats))
                if f.seat is None and not on:
                    why = f"no component of {product} sits on {f.target}"
                elif f.seat is not None and f.seat not in on:
                    what = f.target if f.target in mates else f"a {stock[f.target]}"
                    why = (f"{f.seat} does not sit on {f.target} in {product} "
                           + (f"(on it sit: {', '.join(on)})" if on else f"(nothing sits on {what})"))
        if why is not None:
            raise FaultSpecError(f"fault {f.spec()!r} can never fire on {product}: {why}")
