"""`check_cell`: does a cell behave as the supervisor assumes? (After
scikit-learn's `check_estimator`.)

kb/ and repl/ drive any `sim.protocol.CellProtocol`; its docstring states the
contract. This suite checks an implementation against it, so that a new one
(a replay, an adapter for a real controller over OPC UA) fails here, with the
name of the broken promise, rather than deep inside a supervised run::

    from recall.sim.conformance import check_cell
    check_cell(lambda: Cell(layout, seed=0), script)      # raises CellCheckError

`cell_factory` builds a fresh cell in its initial state on each call (for a
real controller: connect and home). `script` is what the cell is driven
through, as (task label, [elementary ops]) pairs like `run_task_ops` takes;
the default only ascends, which any cell can do. Besides the script, the
suite sends one unknown and one malformed op: both must be rejected before
anything moves, so the suite is safe on hardware. `deterministic=False`
skips the determinism check (real sensors are noisy).
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .protocol import CellProtocol, UnknownOperation, normalize_op
from .readings import N_SAMPLES, Reading, op_text

Script = Sequence[tuple[str, Sequence[Any]]]

DEFAULT_SCRIPT: Script = (("ascend", [("ascend",)]),)
N_CHANNELS = 6
UNKNOWN_OP = ("no_such_elementary_operation",)
MALFORMED_OP = 42
# the presence sensors kb/ and repl/ read by name (the rest via sensor_path/2)
REQUIRED_PRESENCE: dict[str, tuple[type, ...]] = {
    "gripper_holding": (bool,), "tool": (str, type(None)), "in_position": (bool,), "mates": (dict,)}

CHECKS: dict[str, str] = {
    "is_cell_protocol": "the factory builds a CellProtocol",
    "clock_is_a_float": "t is a finite number",
    "presence_is_plain_data": "presence() is a JSON-serializable dict with the required sensors",
    "assembled_is_a_list_of_str": "assembled() is a list of str",
    "assembled_matches_mates": "assembled() lists exactly the mates that presence() reads True",
    "snapshot_is_plain_data": "snapshot() is a JSON-serializable dict",
    "sensor_reads_change_nothing": "presence(), assembled(), snapshot() move no time and change no reading",
    "begin_task_accepted": "begin_task returns None and moves no time",
    "unknown_op_rejected": "an unknown op raises UnknownOperation, clock and presence unchanged",
    "malformed_op_rejected": "a malformed op raises UnknownOperation, clock and presence unchanged",
    "execute_runs_the_script": "every op of the script executes without raising",
    "reading_is_a_Reading": "execute returns a sim.readings.Reading",
    "reading_fields": "op names the op; completed is a bool; note is a str; presence a dict",
    "reading_ft_shape": f"ft is {N_SAMPLES} samples of {N_CHANNELS} finite floats",
    "reading_clock": "sim_time is t after the op, sim_time - duration is t before, duration >= 0",
    "clock_monotonic": "t never decreases",
    "reading_presence_is_presence": "the reading's presence equals presence() after the op",
    "presence_keys_stable": "presence()'s top-level keys never change",
    "deterministic": "two fresh cells driven alike give identical readings and sensors",
}


class CellCheckError(AssertionError):
    """A cell broke the protocol's contract; `check` names the broken check."""

    def __init__(self, check: str, detail: str):
        self.check = check
        self.detail = detail
        super().__init__(f"check_cell: {check} failed ({CHECKS.get(check, '?')}): {detail}")


def _fail(check: str, detail: str) -> CellCheckError:
    return CellCheckError(check, detail)


def _plain(value: Any, what: str, check: str) -> str:
    """`value` as strict JSON text (so plain data compares exactly)."""
    try:
        return json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise _fail(check, f"{what} is not JSON-serializable plain data: {e}") from None


@dataclass
class _Observed:
    """What one run of the script showed, for the determinism check."""

    readings: list[Reading] = field(default_factory=list)
    sensors: list[str] = field(default_factory=list)   # JSON of (presence, assembled, snapshot) after each task


class _Probe:
    """Checks one cell as it is driven."""

    def __init__(self, cell: Any, required: dict[str, tuple[type, ...]]):
        self.cell = cell
        self.required = required
        self.keys: list[str] | None = None
        self.where = "in the initial state"

    def clock(self) -> float:
        t = self.cell.t
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t):
            raise _fail("clock_is_a_float", f"t = {t!r} {self.where}")
        return float(t)

    def presence(self) -> dict[str, Any]:
        p = self.cell.presence()
        self.check_presence(p, "presence()")
        return p

    def check_presence(self, p: Any, what: str) -> None:
        name = "presence_is_plain_data"
        if not isinstance(p, dict) or not all(isinstance(k, str) for k in p):
            raise _fail(name, f"{what} is {type(p).__name__}, not a dict with str keys, {self.where}")
        _plain(p, f"{what} {self.where}", name)
        for key, types in self.required.items():
            if key not in p:
                raise _fail(name, f"{what} has no {key!r} {self.where}")
            if not isinstance(p[key], types):
                raise _fail(name, f"{what}[{key!r}] = {p[key]!r} {self.where}; expected "
                                  f"{' or '.join(t.__name__ for t in types)}")
        mates = p.get("mates", {})
        if not all(isinstance(k, str) and isinstance(v, bool) for k, v in mates.items()):
            raise _fail(name, f"{what}['mates'] = {mates!r} {self.where}; expected component -> bool")
        keys = list(p)
        if self.keys is None:
            self.keys = keys
        elif set(keys) != set(self.keys):
            gained, lost = sorted(set(keys) - set(self.keys)), sorted(set(self.keys) - set(keys))
            raise _fail("presence_keys_stable", f"{what} {self.where}: keys gained {gained}, lost {lost}")

    def sensors(self) -> str:
        """Check the three sensor reads; their JSON text."""
        p = self.presence()
        a = self.cell.assembled()
        if not isinstance(a, list) or not all(isinstance(c, str) for c in a):
            raise _fail("assembled_is_a_list_of_str", f"assembled() = {a!r} {self.where}")
        on = {c for c, v in p.get("mates", {}).items() if v}
        if set(a) != on or len(a) != len(set(a)):
            raise _fail("assembled_matches_mates", f"assembled() = {sorted(a)} but the mates read True are "
                                                   f"{sorted(on)} {self.where}")
        s = self.cell.snapshot()
        if not isinstance(s, dict):
            raise _fail("snapshot_is_plain_data", f"snapshot() is {type(s).__name__}, not a dict, {self.where}")
        return json.dumps([p, a, json.loads(_plain(s, f"snapshot() {self.where}", "snapshot_is_plain_data"))])

    def unchanged(self, check: str, t0: float, p0: dict[str, Any], after: str) -> None:
        t1 = self.clock()
        if t1 != t0:
            raise _fail(check, f"the clock moved from {t0!r} to {t1!r} {after}")
        p1 = self.cell.presence()
        if p1 != p0:
            diff = sorted(k for k in set(p0) | set(p1) if p0.get(k) != p1.get(k))
            raise _fail(check, f"presence changed in {diff} {after}")

    def rejects(self, check: str, op: Any) -> None:
        t0, p0 = self.clock(), self.presence()
        try:
            r = self.cell.execute(op)
        except UnknownOperation as e:
            if not str(e):
                raise _fail(check, f"UnknownOperation for {op!r} says nothing") from None
        except Exception as e:
            raise _fail(check, f"execute({op!r}) raised {type(e).__name__}: {e}; expected UnknownOperation") from e
        else:
            raise _fail(check, f"execute({op!r}) returned {r!r}; expected UnknownOperation")
        self.unchanged(check, t0, p0, f"by the rejected {op!r}")

    def execute(self, op: Any) -> Reading:
        t0 = self.clock()
        try:
            r = self.cell.execute(op)
        except Exception as e:
            raise _fail("execute_runs_the_script", f"execute({op!r}) raised {type(e).__name__}: {e} "
                                                   f"{self.where}") from e
        t1 = self.clock()
        if not isinstance(r, Reading):
            raise _fail("reading_is_a_Reading", f"execute({op!r}) returned {type(r).__name__} {self.where}")
        want = normalize_op(op)
        if not isinstance(r.op, tuple) or not r.op or r.op[0] != want[0]:
            raise _fail("reading_fields", f"reading.op = {r.op!r} for {op_text(want)} {self.where}")
        if not isinstance(r.completed, bool):
            raise _fail("reading_fields", f"reading.completed = {r.completed!r} {self.where}")
        if not isinstance(r.note, str):
            raise _fail("reading_fields", f"reading.note = {r.note!r} {self.where}")
        self.check_ft(r.ft)
        tol = 1e-9 * max(1.0, abs(t1))
        if t1 < t0:
            raise _fail("clock_monotonic", f"t went back from {t0!r} to {t1!r} {self.where}")
        if not (isinstance(r.sim_time, (int, float)) and isinstance(r.duration, (int, float))):
            raise _fail("reading_clock", f"sim_time {r.sim_time!r}, duration {r.duration!r} {self.where}")
        if r.duration < 0 or abs(r.sim_time - t1) > tol or abs(r.sim_time - r.duration - t0) > tol:
            raise _fail("reading_clock", f"sim_time {r.sim_time!r}, duration {r.duration!r}, but t went "
                                         f"{t0!r} -> {t1!r} {self.where}")
        now = self.presence()
        self.check_presence(r.presence, "reading.presence")
        if r.presence != now:
            diff = sorted(k for k in set(now) | set(r.presence) if now.get(k) != r.presence.get(k))
            raise _fail("reading_presence_is_presence", f"reading.presence and presence() differ in {diff} "
                                                        f"{self.where}")
        return r

    def check_ft(self, ft: Any) -> None:
        name = "reading_ft_shape"
        try:
            rows = [list(s) for s in ft]
        except TypeError:
            raise _fail(name, f"ft = {ft!r} is not a sequence of samples {self.where}") from None
        shape = f"{len(rows)} x {sorted({len(r) for r in rows})}"
        if len(rows) != N_SAMPLES or any(len(r) != N_CHANNELS for r in rows):
            raise _fail(name, f"ft is {shape} {self.where}, expected {N_SAMPLES} x {N_CHANNELS}")
        for i, row in enumerate(rows):
            for v in row:
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise _fail(name, f"ft sample {i} holds {v!r} {self.where}, expected finite floats")


def _run(probe: _Probe, script: Script) -> _Observed:
    """Drive the probe's cell through the script, checking every reading."""
    seen = _Observed()
    for i, (label, ops) in enumerate(script, start=1):
        probe.cell.begin_task(i, label)
        for k, op in enumerate(ops, start=1):
            probe.where = f"after op {k} {op_text(normalize_op(op))} of task {i} {label!r}"
            seen.readings.append(probe.execute(op))
        probe.where = f"after task {i} {label!r}"
        seen.sensors.append(probe.sensors())
    return seen


def _first_difference(a: _Observed, b: _Observed, script: Script) -> str | None:
    where = [(i, label, op) for i, (label, ops) in enumerate(script, start=1) for op in ops]
    for (i, label, op), ra, rb in zip(where, a.readings, b.readings):
        if ra != rb:
            fields = [f for f in ("op", "completed", "sim_time", "duration", "ft", "presence", "note")
                      if getattr(ra, f) != getattr(rb, f)]
            return f"the readings of {op_text(normalize_op(op))} in task {i} {label!r} differ in {fields}"
    for (i, (label, _)), sa, sb in zip(enumerate(script, start=1), a.sensors, b.sensors):
        if sa != sb:
            return f"presence/assembled/snapshot after task {i} {label!r} differ"
    return None


def check_cell(cell_factory: Callable[[], Any], script: Script = DEFAULT_SCRIPT, *, deterministic: bool = True,
               required_presence: dict[str, tuple[type, ...]] | None = None) -> list[str]:
    """Check the cells `cell_factory` builds against the CellProtocol contract.

    Returns the names of the checks passed (all of CHECKS, less `deterministic`
    when not asked for); raises CellCheckError naming the first that fails."""
    required = REQUIRED_PRESENCE if required_presence is None else required_presence
    cell = cell_factory()
    if not isinstance(cell, CellProtocol):
        missing = [m for m in ("t", "execute", "begin_task", "presence", "assembled", "snapshot")
                   if not hasattr(cell, m)]
        raise _fail("is_cell_protocol", f"{type(cell).__name__} lacks {missing}")
    probe = _Probe(cell, required)
    t0, p0 = probe.clock(), probe.presence()
    first = probe.sensors()
    if probe.sensors() != first:
        raise _fail("sensor_reads_change_nothing", "a second presence()/assembled()/snapshot() reads differently")
    probe.unchanged("sensor_reads_change_nothing", t0, p0, "by reading the sensors")
    try:
        back = cell.begin_task(1, "check_cell")
    except Exception as e:
        raise _fail("begin_task_accepted", f"begin_task(1, 'check_cell') raised {type(e).__name__}: {e}") from e
    if back is not None:
        raise _fail("begin_task_accepted", f"begin_task returned {back!r}")
    probe.unchanged("begin_task_accepted", t0, p0, "by begin_task")
    probe.rejects("unknown_op_rejected", UNKNOWN_OP)
    probe.rejects("malformed_op_rejected", MALFORMED_OP)
    _run(probe, script)
    passed = [c for c in CHECKS if c != "deterministic"]
    if deterministic:
        a, b = _Probe(cell_factory(), required), _Probe(cell_factory(), required)
        seen_a = _run(a, script)     # `a` wholly before `b`: cells must not share state
        seen_b = _run(b, script)
        diff = _first_difference(seen_a, seen_b, script)
        if diff is not None:
            raise _fail("deterministic", diff)
        passed.append("deterministic")
    return passed
