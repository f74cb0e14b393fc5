"""check_cell: the simulated cell passes it, and broken cells fail it with the
named check (so the suite cannot pass vacuously)."""
from __future__ import annotations

import dataclasses
import itertools
from typing import Any

import pytest

from recall.sim.cell import Cell
from recall.sim.conformance import CHECKS, CellCheckError, check_cell
from recall.sim.executor import run_task_ops
from recall.sim.protocol import UnknownOperation
from recall.sim.readings import Reading


def test_the_sim_cell_passes_over_the_nominal_plan(layout, nominal_items):
    assert check_cell(lambda: Cell(layout, seed=0), nominal_items) == list(CHECKS)


def test_a_faulted_cell_passes_through_its_failures(layout, nominal_items):
    faults = ["slip:op=10", "defective:peg_o3@self"]
    script = nominal_items[:16]
    assert not run_task_ops(Cell(layout, faults, seed=2), script).completed   # failures in the script
    assert check_cell(lambda: Cell(layout, faults, seed=2), script) == list(CHECKS)


def test_the_default_script_needs_no_layout_knowledge(layout):
    assert "deterministic" not in check_cell(lambda: Cell(layout), deterministic=False)


SEEDS = itertools.count(1)


class Broken:
    """A cell wrapping the sim with one promise broken."""

    def __init__(self, layout: Any, how: str):
        self.cell = Cell(layout, seed=next(SEEDS) if how == "noisy" else 0)   # noisy: a new seed each time
        self.how = how
        self.ops = 0

    @property
    def t(self) -> float:
        return self.cell.t

    def begin_task(self, index: int, label: str) -> None:
        self.cell.begin_task(index, label)

    def execute(self, op: Any) -> Reading:
        if self.how == "accepts_unknown" and op == ("no_such_elementary_operation",):
            return self.cell.execute(("ascend",))
        if self.how == "wrong_exception" and op == ("no_such_elementary_operation",):
            raise KeyError(op)
        before = self.cell.presence()
        r = self.cell.execute(op)
        self.ops += 1
        if self.how == "ft_14_samples":
            r = dataclasses.replace(r, ft=r.ft[1:])
        elif self.how == "ft_5_channels":
            r = dataclasses.replace(r, ft=tuple(s[:5] for s in r.ft))
        elif self.how == "ft_nan":
            r = dataclasses.replace(r, ft=((float("nan"),) * 6,) + r.ft[1:])
        elif self.how == "stale_presence":
            r = dataclasses.replace(r, presence=before)
        elif self.how == "sim_time_off":
            r = dataclasses.replace(r, sim_time=r.sim_time + 0.5)
        elif self.how == "op_renamed":
            r = dataclasses.replace(r, op=("something_else",))
        return r

    def presence(self) -> dict[str, Any]:
        p = self.cell.presence()
        if self.how == "keys_grow" and self.ops > 2:
            p["extra"] = True
        if self.how == "tool_missing":
            del p["tool"]
        if self.how == "reads_move_time":
            self.cell.world.t += 0.001
        return p

    def assembled(self) -> list[str]:
        if self.how == "assembled_everything":
            return sorted(self.cell.layout.products["cranfield"])
        return self.cell.assembled()

    def snapshot(self) -> dict[str, Any]:
        s = self.cell.snapshot()
        if self.how == "snapshot_not_plain":
            s["handle"] = object()
        return s


class NoSnapshot:
    t = 0.0

    def execute(self, op: Any) -> Reading:
        raise UnknownOperation(str(op))

    def begin_task(self, index: int, label: str) -> None:
        pass

    def presence(self) -> dict[str, Any]:
        return {}

    def assembled(self) -> list[str]:
        return []


@pytest.mark.parametrize("how, check", [
    ("ft_14_samples", "reading_ft_shape"),
    ("ft_5_channels", "reading_ft_shape"),
    ("ft_nan", "reading_ft_shape"),
    ("accepts_unknown", "unknown_op_rejected"),
    ("wrong_exception", "unknown_op_rejected"),
    ("stale_presence", "reading_presence_is_presence"),
    ("sim_time_off", "reading_clock"),
    ("op_renamed", "reading_fields"),
    ("keys_grow", "presence_keys_stable"),
    ("tool_missing", "presence_is_plain_data"),
    ("reads_move_time", "sensor_reads_change_nothing"),
    ("assembled_everything", "assembled_matches_mates"),
    ("snapshot_not_plain", "snapshot_is_plain_data"),
    ("noisy", "deterministic"),
])
def test_a_broken_cell_fails_the_named_check(layout, nominal_items, how, check):
    with pytest.raises(CellCheckError) as e:
        check_cell(lambda: Broken(layout, how), nominal_items[:5])
    assert e.value.check == check
    assert str(e.value).startswith(f"check_cell: {check} failed")


def test_the_unbroken_wrapper_passes(layout, nominal_items):
    assert check_cell(lambda: Broken(layout, "none"), nominal_items[:5]) == list(CHECKS)


def test_a_non_cell_fails_the_protocol_check():
    with pytest.raises(CellCheckError, match="is_cell_protocol.*snapshot"):
        check_cell(NoSnapshot)
