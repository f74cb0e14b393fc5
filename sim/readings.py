"""Sensor readings and the wrist force/torque model.

The F/T sensor sits at the wrist flange, `SENSOR_HEIGHT` above the
fingertips, axes aligned with the tool. Planar contact forces come from Pymunk
contact impulses (impulse / dt). The top view has no z, so the vertical force
comes from the 1-D model of the quill: the payload's weight at its centre of
mass plus the reaction of whatever the load or fingers press on, modelled as
a stiff spring (`Z_STIFFNESS`) or, while inserting, the part's insertion
friction. Torques are r x F of each of these forces about the sensor, so an
off-centre reaction (a flaw at one end of a bar) shows in Tx/Ty.

Like the UCI "Robot Execution Failures" traces, a reading keeps 15 samples
spaced `SAMPLE_EVERY` steps at the end of the motion.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any

G = 9.81
SENSOR_HEIGHT = 0.06     # m from fingertips to the F/T sensor
Z_STIFFNESS = 2.0e4      # N/m, stiffness of a hard vertical contact
N_SAMPLES = 15
SAMPLE_EVERY = 4         # steps between samples
FORCE_NOISE = 0.05       # N (1 sigma)
TORQUE_NOISE = 0.002     # N m (1 sigma)

FT = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class Reading:
    """What the cell reports after one elementary operation."""

    op: tuple
    completed: bool
    sim_time: float                      # cell clock at the end of the op
    duration: float
    ft: tuple[FT, ...]                   # 15 x (Fx Fy Fz Tx Ty Tz), tool frame
    presence: dict[str, Any]
    note: str = ""                       # controller status, e.g. why it stopped

    def to_json(self) -> dict[str, Any]:
        return {"op": op_text(self.op), "completed": self.completed,
                "sim_time": round(self.sim_time, 4), "duration": round(self.duration, 4),
                "ft": [[round(v, 4) for v in s] for s in self.ft],
                "sensors": self.presence, "note": self.note}


def op_text(op: Any) -> str:
    """Prolog-like text of an elementary-op tuple, e.g. move_above(mate(cranfield,sp1))."""
    if isinstance(op, tuple) and op and isinstance(op[0], str):
        if len(op) == 1:
            return op[0]
        return f"{op[0]}({','.join(op_text(a) for a in op[1:])})"
    if isinstance(op, float):
        return f"{op:g}"
    return str(op)


def cross(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@dataclass
class FTRecorder:
    """Accumulates per-step wrench samples of one elementary operation."""

    rng: random.Random
    samples: list[FT] = field(default_factory=list)

    def add(self, sensor: tuple[float, float, float], heading: float,
            forces: list[tuple[tuple[float, float, float], tuple[float, float, float]]]) -> FT:
        """Record the wrench of (point, force) pairs in world coordinates."""
        F = [0.0, 0.0, 0.0]
        T = [0.0, 0.0, 0.0]
        for p, f in forces:
            r = (p[0] - sensor[0], p[1] - sensor[1], p[2] - sensor[2])
            t = cross(r, f)
            for i in range(3):
                F[i] += f[i]
                T[i] += t[i]
        c, s = math.cos(heading), math.sin(heading)
        g = self.rng.gauss
        w: FT = (c * F[0] + s * F[1] + g(0, FORCE_NOISE), -s * F[0] + c * F[1] + g(0, FORCE_NOISE),
                 F[2] + g(0, FORCE_NOISE),
                 c * T[0] + s * T[1] + g(0, TORQUE_NOISE), -s * T[0] + c * T[1] + g(0, TORQUE_NOISE),
                 T[2] + g(0, TORQUE_NOISE))
        self.samples.append(w)
        return w

    def trace(self) -> tuple[FT, ...]:
        """The last 15 samples, SAMPLE_EVERY steps apart, padded at the front."""
        picked = self.samples[::-1][::SAMPLE_EVERY][:N_SAMPLES][::-1]
        if not picked:
            picked = [(0.0,) * 6]  # type: ignore[list-item]
        while len(picked) < N_SAMPLES:
            picked.insert(0, picked[0])
        return tuple(picked)
