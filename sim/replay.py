"""Record a cell's run and replay it: `Recorder` wraps any cell, `ReplayCell`
plays the recording back as a cell of its own.

A replay is a cell without physics: the supervisor, the monitor and
`check_cell` can be run against readings recorded once (from the simulator
or, later, from a real cell) in milliseconds, and a run can be kept as a
fixture. The replay only answers the op sequence it recorded; any other op
raises `ReplayDivergence`, saying which op was expected, so a changed
supervisor shows where it parts from the recorded run.

Recordings are data: JSON, never pickle (a recording may come from
elsewhere, and loading one must not run code). Floats keep full precision,
so a replayed Reading equals the recorded one exactly.
"""
from __future__ import annotations

import copy
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from .protocol import UnknownOperation, normalize_op
from .readings import Reading, op_text

FORMAT = "recall.sim.recording"
VERSION = 1


class ReplayDivergence(UnknownOperation):
    """The replay was asked for another op than its recording has next.

    An UnknownOperation: like an op a cell does not implement, it is refused
    before anything happens, and the replay stays where it was."""


class RecordingError(ValueError):
    """A recording file that cannot be read."""


def _op_json(op: Any) -> Any:
    return [_op_json(a) for a in op] if isinstance(op, tuple) else op


def _op_tuple(x: Any) -> Any:
    return tuple(_op_tuple(a) for a in x) if isinstance(x, list) else x


def _plain(value: Any) -> Any:
    """`value` as it comes back from JSON (tuples become lists)."""
    return json.loads(json.dumps(value, allow_nan=False))


def reading_to_json(r: Reading) -> dict[str, Any]:
    """A Reading as JSON data, unrounded (unlike Reading.to_json, which is for people)."""
    return {"op": _op_json(r.op), "completed": r.completed, "sim_time": r.sim_time, "duration": r.duration,
            "ft": [list(s) for s in r.ft], "presence": r.presence, "note": r.note}


def reading_from_json(d: dict[str, Any]) -> Reading:
    return Reading(_op_tuple(d["op"]), bool(d["completed"]), float(d["sim_time"]), float(d["duration"]),
                   tuple(tuple(float(v) for v in s) for s in d["ft"]), d["presence"], str(d["note"]))


@dataclass
class Step:
    """One executed op: the task announced when it ran, its reading, the sensors after it."""

    task: tuple[int, str]
    op: tuple
    reading: Reading
    after: dict[str, Any]     # {"t", "presence", "assembled", "snapshot"}, plain data

    def to_json(self) -> dict[str, Any]:
        return {"task": list(self.task), "op": _op_json(self.op), "reading": reading_to_json(self.reading),
                "after": self.after}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> Step:
        i, label = d["task"]
        return cls((int(i), str(label)), _op_tuple(d["op"]), reading_from_json(d["reading"]), d["after"])


@dataclass
class Recording:
    """The sensors before the first op and every executed op after them."""

    initial: dict[str, Any]
    steps: list[Step] = field(default_factory=list)
    meta: dict[str, Any] = field(default_factory=dict)   # provenance: layout, faults, seed, ...

    def to_json(self) -> dict[str, Any]:
        return {"format": FORMAT, "version": VERSION, "meta": self.meta, "initial": self.initial,
                "steps": [s.to_json() for s in self.steps]}

    @classmethod
    def from_json(cls, d: Any) -> Recording:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise RecordingError(f"not a {FORMAT} document")
        if d.get("version") != VERSION:
            raise RecordingError(f"{FORMAT} version {d.get('version')!r}; this reader knows {VERSION}")
        try:
            return cls(d["initial"], [Step.from_json(s) for s in d["steps"]], dict(d.get("meta", {})))
        except (KeyError, TypeError, ValueError) as e:
            raise RecordingError(f"malformed {FORMAT}: {type(e).__name__}: {e}") from None

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_json(), allow_nan=False))
        return path

    @classmethod
    def load(cls, path: str | Path) -> Recording:
        try:
            data = json.loads(Path(path).read_text())
        except json.JSONDecodeError as e:
            raise RecordingError(f"{path}: not JSON: {e}") from None
        return cls.from_json(data)


def _sensors(cell: Any) -> dict[str, Any]:
    return _plain({"t": cell.t, "presence": cell.presence(), "assembled": cell.assembled(),
                   "snapshot": cell.snapshot()})


class Recorder:
    """A cell that records what the cell it wraps does (a CellProtocol itself).

    Ops the wrapped cell rejects are not recorded. Anything else (fault_log,
    frames, ...) is the wrapped cell's."""

    def __init__(self, cell: Any, meta: dict[str, Any] | None = None):
        self.cell = cell
        self.task: tuple[int, str] = (0, "")
        self.recording = Recording(_sensors(cell), [], dict(meta or {}))

    @property
    def t(self) -> float:
        return self.cell.t

    def begin_task(self, index: int, label: str) -> None:
        self.cell.begin_task(index, label)
        self.task = (index, label)

    def execute(self, op: Any) -> Reading:
        r = self.cell.execute(op)
        kept = replace(r, presence=_plain(r.presence))   # as a saved recording gives it back
        self.recording.steps.append(Step(self.task, normalize_op(op), kept, _sensors(self.cell)))
        return r

    def presence(self) -> dict[str, Any]:
        return self.cell.presence()

    def assembled(self) -> list[str]:
        return self.cell.assembled()

    def snapshot(self) -> dict[str, Any]:
        return self.cell.snapshot()

    def __getattr__(self, name: str) -> Any:
        return getattr(self.cell, name)


class ReplayCell:
    """A cell that plays a Recording back; a CellProtocol.

    `execute` returns the recorded reading of the next op if it is the op
    asked for, in the task announced when it was recorded; otherwise it
    raises ReplayDivergence and stays put. The sensors read what they read
    after the last op replayed (begin_task changes nothing but the task)."""

    def __init__(self, recording: Recording):
        self.recording = recording
        self.position = 0                      # ops replayed so far
        self.task: tuple[int, str] = (0, "")
        self._now = recording.initial

    @classmethod
    def from_file(cls, path: str | Path) -> ReplayCell:
        return cls(Recording.load(path))

    @property
    def t(self) -> float:
        return float(self._now["t"])

    @property
    def finished(self) -> bool:
        """Every recorded op has been replayed."""
        return self.position == len(self.recording.steps)

    def begin_task(self, index: int, label: str) -> None:
        self.task = (index, label)

    def execute(self, op: Any) -> Reading:
        op = normalize_op(op)
        steps = self.recording.steps
        asked = f"{op_text(op)} in task {self.task[0]} {self.task[1]!r}"
        if self.position >= len(steps):
            raise ReplayDivergence(f"replay diverged: the recording ends after {len(steps)} ops; asked {asked}")
        step = steps[self.position]
        if op != step.op or self.task != step.task:
            raise ReplayDivergence(f"replay diverged at op {self.position + 1}: recorded {op_text(step.op)} in "
                                   f"task {step.task[0]} {step.task[1]!r}; asked {asked}")
        self.position += 1
        self._now = step.after
        return replace(step.reading, presence=copy.deepcopy(step.reading.presence))

    def presence(self) -> dict[str, Any]:
        return copy.deepcopy(self._now["presence"])

    def assembled(self) -> list[str]:
        return list(self._now["assembled"])

    def snapshot(self) -> dict[str, Any]:
        return copy.deepcopy(self._now["snapshot"])
