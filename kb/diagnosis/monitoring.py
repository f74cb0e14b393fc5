"""Execution monitoring: each elementary operation's reading against what the
kb says the sensors must show.

Two kinds of knowledge, both kb data:

* presence expectations (kb/monitoring.kb, `expect/4`): after an elementary
  op of a task op, a named sensor reads a value (or reads as it did before);
* the nominal force/torque envelope (kb/diagnosis_envelope.kb,
  `ft_envelope/5`), learned from nominal runs over many seeds with a margin:
  per (task op, elementary op, load part type), the band every sample of
  every channel stays in.

A reading is anything with the fields of `sim.readings.Reading` (`op`,
`completed`, `sim_time`, `duration`, `ft` 15 x 6, `presence`, `note`): kb never
imports sim. The controller's own stop (a reading that did not complete) is a
deviation too.

Use::

    mon = Monitor(engine)                    # an engine with the shipped kb
    event = mon.check(task_op, reading, before=previous_presence, state=belief)
    if event: ...                            # a FailureEvent: what broke
    mon.check_belief(state, presence)        # [] or the disagreements

`Monitor.check` returns None when the reading is nominal. `check_belief`
compares the believed state's facts (`belief_sensor/2`) with the presence
sensors, after a task operation.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from recall.kb import KB_DIR
from recall.kb.state import State
from recall.lang import Engine, RecallError, writeq
from recall.lang.terms import Atom, Struct, Var, deref, from_python, resolve, to_list

N_SAMPLES = 15
N_CHANNELS = 6
CHANNELS = ("fx", "fy", "fz", "tx", "ty", "tz")
MONITORING_FILES = ("diagnoses.kb", "monitoring.kb", "diagnosis_rules.kb", "fault_diagnosis.kb")
ENVELOPE_FILE = KB_DIR / "diagnosis_envelope.kb"
ANY = "any"


class MonitorError(RecallError):
    """A reading or a knowledge file the monitor cannot use."""


@dataclass
class Deviation:
    """One expectation that does not hold."""

    sensor: str          # e.g. "mate(cb1)", "ft(fz)", "controller"
    expected: str
    got: str

    def text(self) -> str:
        return f"{self.sensor}: expected {self.expected}, read {self.got}"

    def to_json(self) -> dict[str, str]:
        return {"sensor": self.sensor, "expected": self.expected, "got": self.got}


@dataclass
class FailureEvent:
    """A deviation seen after one elementary operation of a task operation."""

    task_op: Any                     # ground term
    elementary: tuple                # the elementary op, as the cell ran it
    reading: Any                     # its reading
    before: dict[str, Any]           # presence sensors before the elementary op
    deviations: list[Deviation]      # first the one that names the failure
    readings: list[Any] = field(default_factory=list)   # the task op's readings so far

    @property
    def expectation(self) -> str:
        return self.deviations[0].text()

    def to_json(self) -> dict[str, Any]:
        from recall.lang import writeq as wq
        return {"op": wq(self.task_op), "elementary": op_text(self.elementary),
                "expectation": self.expectation,
                "deviations": [d.to_json() for d in self.deviations],
                "sim_time": round(float(self.reading.sim_time), 4)}


def op_text(op: Any) -> str:
    if isinstance(op, tuple) and op and isinstance(op[0], str):
        return op[0] if len(op) == 1 else f"{op[0]}({','.join(op_text(a) for a in op[1:])})"
    if isinstance(op, float):
        return f"{op:g}"
    return str(op)


def op_term(op: Any) -> Any:
    """An elementary-op tuple ('move_above', ('mate', 'cranfield', 'cb1')) as a term."""
    if isinstance(op, tuple) and op and isinstance(op[0], str):
        if len(op) == 1:
            return Atom(op[0])
        return Struct(op[0], tuple(op_term(a) for a in op[1:]))
    return from_python(op)


def sensor_value(v: Any) -> Any:
    """A presence value as a term: True/False -> true/false, None -> none."""
    if v is None:
        return Atom("none")
    if isinstance(v, bool):
        return Atom("true" if v else "false")
    if isinstance(v, str):
        return Atom(v)
    return v


def check_trace(ft: Any) -> list[tuple[float, ...]]:
    """The 15 x 6 trace as float rows, or a MonitorError naming its shape."""
    try:
        rows = [tuple(float(v) for v in s) for s in ft]
    except (TypeError, ValueError):
        raise MonitorError("force/torque trace: expected 15 samples of 6 numbers") from None
    if len(rows) != N_SAMPLES or any(len(r) != N_CHANNELS for r in rows):
        shape = f"{len(rows)} x {sorted({len(r) for r in rows})}"
        raise MonitorError(f"force/torque trace of the wrong shape: {shape}, expected {N_SAMPLES} x {N_CHANNELS}")
    return rows


def knowledge_engine(engine: Engine | None = None) -> Engine:
    """An engine with the shipped kb and the monitoring and diagnosis files
    (loaded once into `engine` if given)."""
    if engine is None:
        from recall.kb.load import load_engine
        engine = load_engine()
    if ("expect", 4) not in engine.preds:
        for name in MONITORING_FILES:
            if name == "diagnoses.kb" and ("failure_diagnosis", 4) in engine.preds:
                continue
            engine.consult_file(str(KB_DIR / name))
    return engine


@dataclass
class Envelope:
    """Per-key bands of every channel: key -> (lo[6], hi[6])."""

    bands: dict[tuple[str, str, str], tuple[tuple[float, ...], tuple[float, ...]]]

    def band(self, task: str, elem: str, load: str) -> tuple[tuple[float, ...], tuple[float, ...]] | None:
        """The band learned for this key; for a task not seen with this load,
        the band of the load over every task (the weight on the wrist is the
        load's), then of the task over every load, then of the elementary op."""
        for key in ((task, elem, load), (ANY, elem, load), (task, elem, ANY), (ANY, elem, ANY)):
            b = self.bands.get(key)
            if b is not None:
                return b
        return None

    @classmethod
    def from_engine(cls, engine: Engine) -> Envelope:
        bands = {}
        if ("ft_envelope", 5) in engine.preds:
            t, e, ld, lo, hi = (Var() for _ in range(5))
            for _ in engine.run(Struct("ft_envelope", (t, e, ld, lo, hi))):
                key = (writeq(resolve(t)), writeq(resolve(e)), writeq(resolve(ld)))
                los, his = to_list(resolve(lo)), to_list(resolve(hi))
                numbers = [deref(v) for v in (los or []) + (his or [])]
                if los is None or his is None or len(los) != N_CHANNELS or len(his) != N_CHANNELS \
                        or not all(type(v) in (int, float) for v in numbers):
                    raise MonitorError(f"ft_envelope{key}: expected two lists of {N_CHANNELS} numbers")
                bands[key] = (tuple(float(v) for v in los), tuple(float(v) for v in his))
        by_load: dict[tuple[str, str, str], tuple[tuple[float, ...], tuple[float, ...]]] = {}
        for (task, elem, load), (lo, hi) in bands.items():
            if task == ANY or load == ANY:
                continue
            key = (ANY, elem, load)
            if key in by_load:
                lo0, hi0 = by_load[key]
                lo, hi = tuple(map(min, lo0, lo)), tuple(map(max, hi0, hi))
            by_load[key] = (lo, hi)
        for key, b in by_load.items():
            bands.setdefault(key, b)
        return cls(bands)


def load_envelope(engine: Engine, path: str | Path | None = ENVELOPE_FILE) -> Envelope:
    """The envelope facts of `path` (added to `engine` once): read as data,
    never run -- ft_envelope/5 facts only; a directive or a rule is a
    MonitorError with its file:line."""
    if path is not None and ("ft_envelope", 5) not in engine.preds and Path(path).exists():
        from recall.kb.load import ENVELOPE_FACTS, load_data_file
        used = load_data_file(engine, str(path), ENVELOPE_FACTS, "diagnosis envelope file", error=MonitorError)
        try:
            return Envelope.from_engine(engine)
        except MonitorError as exc:
            raise MonitorError(f"{used}: {exc}") from None
    return Envelope.from_engine(engine)


class Monitor:
    """Checks readings against the kb's expectations and the F/T envelope."""

    def __init__(self, engine: Engine | None = None, envelope: Envelope | None = None) -> None:
        self.engine = knowledge_engine(engine)
        self.envelope = envelope if envelope is not None else load_envelope(self.engine)
        self._expect: dict[tuple[Any, Any], list[tuple[Any, Any, str]]] = {}
        self._paths: dict[Any, list[Any] | None] = {}

    # -- the knowledge, cached per ground key ----------------------------------
    def expectations(self, task_op: Any, elem: Any) -> list[tuple[Any, Any, str]]:
        """(sensor term, value term, sensor text) of expect/4 for this pair
        (elem None: expect_end/3 of the task op)."""
        key = (task_op, elem)
        hit = self._expect.get(key)
        if hit is None:
            s, v = Var(), Var()
            hit = []
            goal = Struct("expect", (task_op, elem, s, v)) if elem is not None else \
                Struct("expect_end", (task_op, s, v))
            for _ in self.engine.run(goal):
                sensor, value = resolve(s), resolve(v)
                hit.append((sensor, value, writeq(sensor)))
            self._expect[key] = hit
        return hit

    def path(self, sensor: Any) -> list[Any] | None:
        if sensor not in self._paths:
            p = Var()
            found = None
            for _ in self.engine.run(Struct("sensor_path", (sensor, p))):
                found = [writeq(x) if type(x) is Atom else x for x in (to_list(resolve(p)) or [])]
                break
            self._paths[sensor] = found
        return self._paths[sensor]

    def read(self, presence: dict[str, Any], sensor: Any) -> Any:
        """The value a presence record gives a sensor term, as a term (None: no such sensor)."""
        path = self.path(sensor)
        if path is None:
            return None
        v: Any = presence
        for k in path:
            if not isinstance(v, dict) or k not in v:
                return None
            v = v[k]
        return sensor_value(v)

    def load(self, task_op: Any, state: Any = None) -> str:
        """The part type held or picked up during the task op (task_load/2);
        `none` if it handles none, `any` when no believed state is given."""
        p = Var()
        with self.engine.overlay(state if state is not None else State(())) as e:
            for _ in e.run(Struct("task_load", (task_op, p))):
                v = deref(p)
                return writeq(v) if type(v) is Atom else ANY
        return "none" if state is not None else ANY

    def unchecked(self, elem: str, level: Any) -> bool:
        """ft_unchecked/2: the F/T envelope does not apply to this elementary
        op started at this quill level (a withdrawal from a jammed insertion
        is no nominal motion)."""
        if level is None or ("ft_unchecked", 2) not in self.engine.preds:
            return False
        key = ("unchecked", elem, level)
        hit = self._paths.get(key)
        if hit is None:
            hit = self._paths[key] = self.engine.once(Struct("ft_unchecked", (Atom(elem), sensor_value(level))))
        return bool(hit)

    # -- the checks -----------------------------------------------------------
    def check(self, task_op: Any, reading: Any, before: dict[str, Any] | None = None,
              state: Any = None, readings: Sequence[Any] = (), load: str | None = None,
              last: bool = False) -> FailureEvent | None:
        """The failure event of one elementary op's reading, or None.

        `before` is the presence record before the elementary op (for
        `unchanged` expectations); `state` the believed state (to find the
        load of ops that name only an object); `readings` the task op's
        readings so far, kept in the event for the diagnoser; `last` says the
        reading ends the task op (its expect_end/3 apply too)."""
        task_op = deref(task_op)
        elem = tuple(reading.op) if isinstance(reading.op, (tuple, list)) else (str(reading.op),)
        presence = reading.presence
        if not isinstance(presence, dict):
            raise MonitorError("reading without a presence record")
        trace = check_trace(reading.ft)
        devs: list[Deviation] = []
        expected = self.expectations(task_op, op_term(elem))
        if last:
            expected = expected + self.expectations(task_op, None)
        for sensor, value, text in expected:
            got = self.read(presence, sensor)
            if got is None:
                devs.append(Deviation(text, writeq(value), "no such sensor"))
                continue
            want = value
            if type(value) is Atom and value.name == "unchanged":
                if before is None:
                    continue
                want = self.read(before, sensor)
            if got != want:
                devs.append(Deviation(text, writeq(want), writeq(got)))
        if load is None:
            load = self.load(task_op, state)
        task = task_op.name if type(task_op) in (Struct, Atom) else str(task_op)
        band = None if self.unchecked(elem[0], (before or {}).get("level")) else self.envelope.band(task, elem[0], load)
        if band is not None:
            lo, hi = band
            for c, vals in enumerate(zip(*trace)):
                mn, mx = min(vals), max(vals)
                if mn < lo[c] or mx > hi[c]:
                    worst = mn if lo[c] - mn > mx - hi[c] else mx
                    devs.append(Deviation(f"ft({CHANNELS[c]})", f"{lo[c]:.3g}..{hi[c]:.3g}", f"{worst:.3g}"))
        if not reading.completed:
            devs.append(Deviation("controller", "completed", reading.note or "stopped"))
        if not devs:
            return None
        return FailureEvent(task_op, elem, reading, dict(before or {}), devs, list(readings) or [reading])

    def check_task(self, task_op: Any, readings: Sequence[Any], before: dict[str, Any] | None = None,
                   state: Any = None, complete: bool = True) -> FailureEvent | None:
        """The first failure event among a task op's readings, in order;
        `complete` says the readings are all of the task op's (the expect_end/3
        of the task op apply after the last), not those of a run that stopped
        inside it."""
        prev = before
        load = self.load(deref(task_op), state)
        for i, r in enumerate(readings):
            ev = self.check(task_op, r, prev, state, readings[: i + 1], load,
                            last=complete and i == len(readings) - 1)
            if ev is not None:
                return ev
            prev = r.presence
        return None

    def check_belief(self, state: Any, presence: dict[str, Any]) -> list[Deviation]:
        """Facts of the believed state that the presence sensors contradict."""
        s, v = Var(), Var()
        wanted: list[tuple[Any, Any]] = []
        with self.engine.overlay(state) as e:
            for _ in e.run(Struct("belief_sensor", (s, v))):
                wanted.append((resolve(s), resolve(v)))
        out = []
        for sensor, value in wanted:
            got = self.read(presence, sensor)
            if got is not None and got != value:
                out.append(Deviation(writeq(sensor), writeq(value), writeq(got)))
        return out
