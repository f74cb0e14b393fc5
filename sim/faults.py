"""Fault specifications: parsing and validation.

Faults are ground truth known only to the simulator; the supervisor must infer
them from sensor readings. Every fault is deterministic given the seed.

Syntax (one spec per --fault):
  defective:OBJ[@COMP]   OBJ (an object, or the component it represents) has
                         a flaw at the seat of COMP; without @COMP all its
                         seats are flawed.  e.g. defective:sp1@cb1
  obstacle:X,Y[,size=S][,h=H]
                         unknown box of side S (0.03 m) and height H (0.15 m,
                         taller than the raised gripper) at (X, Y)
  collision:op=N         during task operation N (1-based), something enters
                         the path of the first transfer with a part held
  slip:op=N              the part held slips out of the gripper during the
                         first transfer of task operation N
  toolbreak:TOOL         the gripper TOOL does not close
  jam:FEEDER             FEEDER's chute is jammed: parts do not arrive
  empty:FEEDER           FEEDER's stock is empty
"""
from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass

FAULT_HELP = __doc__.split("Syntax (one spec per --fault):\n", 1)[1]

_NAME = r"[a-z][A-Za-z0-9_#]*"


class FaultSpecError(ValueError):
    """A --fault specification that cannot be understood."""


@dataclass(frozen=True)
class Fault:
    kind: str
    target: str = ""          # object/component, tool or feeder
    seat: str | None = None   # defective: the component whose seat is flawed
    x: float = 0.0
    y: float = 0.0
    size: float = 0.03
    height: float = 0.15
    op: int = 0               # task-op index (1-based) for collision/slip

    def spec(self) -> str:
        if self.kind == "defective":
            return f"defective:{self.target}" + (f"@{self.seat}" if self.seat else "")
        if self.kind == "obstacle":
            return f"obstacle:{self.x:g},{self.y:g},size={self.size:g},h={self.height:g}"
        if self.kind in ("collision", "slip"):
            return f"{self.kind}:op={self.op}"
        return f"{self.kind}:{self.target}"


def _float(text: str, spec: str, what: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise FaultSpecError(f"fault {spec!r}: {what} must be a number, got {text!r}") from None


def parse_fault(spec: str) -> Fault:
    """Parse one spec; raise FaultSpecError with a message naming the problem."""
    s = spec.strip()
    kind, sep, rest = s.partition(":")
    if not sep or not rest:
        raise FaultSpecError(f"fault {spec!r}: expected KIND:ARGS, e.g. defective:sp1@cb1 "
                             "(kinds: defective obstacle collision slip toolbreak jam empty)")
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
        for p in parts[2:]:
            key, eq, val = p.partition("=")
            if not eq or key not in opts:
                raise FaultSpecError(f"fault {spec!r}: unknown obstacle option {p!r} (size=S, h=H)")
            opts[key] = _float(val, spec, key)
            if opts[key] <= 0:
                raise FaultSpecError(f"fault {spec!r}: {key} must be positive")
        return Fault("obstacle", x=x, y=y, size=opts["size"], height=opts["h"])
    if kind in ("collision", "slip"):
        m = re.fullmatch(r"op=(\d+)", rest)
        if not m or int(m.group(1)) < 1:
            raise FaultSpecError(f"fault {spec!r}: expected {kind}:op=N with N >= 1 (a task-op number)")
        return Fault(kind, op=int(m.group(1)))
    if kind in ("toolbreak", "jam", "empty"):
        if not re.fullmatch(_NAME, rest):
            raise FaultSpecError(f"fault {spec!r}: expected {kind}:NAME")
        return Fault(kind, rest)
    raise FaultSpecError(f"fault {spec!r}: unknown kind {kind!r} "
                         "(kinds: defective obstacle collision slip toolbreak jam empty)")


def parse_faults(specs: Iterable[str]) -> list[Fault]:
    return [parse_fault(s) for s in specs]


def validate(faults: Iterable[Fault], tools: Iterable[str], feeders: Iterable[str]) -> None:
    """Reject faults naming a tool or feeder the cell does not have."""
    tools, feeders = set(tools), set(feeders)
    for f in faults:
        if f.kind == "toolbreak" and f.target not in tools:
            raise FaultSpecError(f"fault {f.spec()!r}: no tool {f.target!r} (tools: {', '.join(sorted(tools))})")
        if f.kind in ("jam", "empty") and f.target not in feeders:
            raise FaultSpecError(f"fault {f.spec()!r}: no feeder {f.target!r} "
                                 f"(feeders: {', '.join(sorted(feeders))})")
