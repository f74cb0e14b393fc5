"""Run task-level operations, each given with its elementary expansion.

The kb expands a task operation into elementary ops; this module only runs
them in order. An elementary op that does not complete aborts its task op (a
controller does not press after a failed descent), and the run stops after the
first task op that does not complete, leaving the cell in the failure state
for diagnosis and recovery.
"""
from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .protocol import CellProtocol
from .readings import Reading, op_text

CONTACT_OPS = ("press", "descend")


def task_text(op: Any) -> str:
    """Label of a task op given as text or as (name, args)."""
    if isinstance(op, str):
        return op
    name, args = op
    return f"{name}({','.join(op_text(a) for a in args)})"


@dataclass
class TaskRecord:
    op: str
    readings: list[Reading]
    completed: bool

    @property
    def ft(self) -> tuple:
        """The trace that characterises the op: the failing elementary op's,
        else the last contact motion's (e.g. the press of an assemble)."""
        if not self.readings:
            return ()
        if not self.completed:
            return self.readings[-1].ft
        for r in reversed(self.readings):
            if r.op[0] in CONTACT_OPS:
                return r.ft
        return self.readings[-1].ft

    def to_json(self) -> dict[str, Any]:
        return {"op": self.op, "elementary": [op_text(r.op) for r in self.readings],
                "completed": self.completed,
                "sensors": self.sensors,
                "ft": [[round(v, 4) for v in s] for s in self.ft]}

    @property
    def sensors(self) -> dict[str, Any]:
        """Presence sensors after the op, plus the controller's status line
        of the last elementary op (why it stopped, if it did)."""
        if not self.readings:
            return {}
        return {**self.readings[-1].presence, "status": self.readings[-1].note}


@dataclass
class RunReport:
    ops: list[TaskRecord]
    sim_seconds: float
    wall_seconds: float
    final: dict[str, Any] = field(default_factory=dict)

    @property
    def completed(self) -> bool:
        return all(r.completed for r in self.ops)

    @property
    def rtf(self) -> float:
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else float("inf")

    def to_json(self) -> dict[str, Any]:
        return {"ops": [r.to_json() for r in self.ops], "sim_seconds": round(self.sim_seconds, 4),
                "wall_seconds": round(self.wall_seconds, 4), "rtf": round(self.rtf, 2), "final": self.final}


def run_task_ops(cell: CellProtocol, items: Iterable[tuple[Any, Sequence[Any]]],
                 start_index: int = 1,
                 progress: Callable[[dict[str, Any]], None] | None = None) -> RunReport:
    """Execute (task_op, [elementary ops]) pairs until one does not complete.

    `progress`, if given, is called as each task op starts with {"done": the
    ops finished so far, "total": the ops given (when known), "item": the op}."""
    t0, w0 = cell.t, time.perf_counter()
    records: list[TaskRecord] = []
    total = len(items) if isinstance(items, Sequence) else None
    for i, (op, elementary) in enumerate(items, start=start_index):
        label = task_text(op)
        if progress is not None:
            progress({"done": len(records), "item": label} | ({"total": total} if total is not None else {}))
        cell.begin_task(i, label)
        readings: list[Reading] = []
        ok = True
        for e in elementary:
            r = cell.execute(e)
            readings.append(r)
            if not r.completed:
                ok = False
                break
        records.append(TaskRecord(label, readings, ok))
        if not ok:
            break
    return finish_report(cell, records, t0, w0)


def finish_report(cell: CellProtocol, records: list[TaskRecord], t0: float, w0: float) -> RunReport:
    """The report of a run that started at cell time `t0`, wall time `w0`
    (also for a run another dispatcher drove: the supervisor's, monitored)."""
    wall = time.perf_counter() - w0
    pres = cell.presence()
    final = {"assembled": cell.assembled(), "tool": pres.get("tool"),
             "gripper_holding": pres.get("gripper_holding"), "completed": all(r.completed for r in records)}
    return RunReport(records, cell.t - t0, wall, final)
