"""ReplayCell: a recorded nominal run replays exactly, passes check_cell, and
refuses an op sequence it did not record."""
from __future__ import annotations

import dataclasses
import json

import pytest

from recall.sim.cell import Cell
from recall.sim.conformance import CHECKS, CellCheckError, check_cell
from recall.sim.executor import run_task_ops
from recall.sim.protocol import CellProtocol, UnknownOperation
from recall.sim.replay import Recorder, Recording, RecordingError, ReplayCell, ReplayDivergence


@pytest.fixture(scope="module")
def recorded(layout, nominal_items, tmp_path_factory):
    """A nominal run recorded to a JSON file: (report of the live run, the file)."""
    rec = Recorder(Cell(layout, seed=1), meta={"seed": 1, "faults": []})
    report = run_task_ops(rec, nominal_items)
    assert report.completed
    path = rec.recording.save(tmp_path_factory.mktemp("replay") / "nominal.json")
    assert Recording.load(path) == rec.recording
    return report, path


@pytest.fixture
def recording(recorded):
    return Recording.load(recorded[1])


def test_a_replay_passes_check_cell(recording, nominal_items):
    assert check_cell(lambda: ReplayCell(recording), nominal_items) == list(CHECKS)


def test_a_replay_gives_the_recorded_readings_exactly(recorded, recording, nominal_items):
    live, _ = recorded
    cell = ReplayCell(recording)
    assert isinstance(cell, CellProtocol)
    again = run_task_ops(cell, nominal_items)
    assert [r.readings for r in again.ops] == [r.readings for r in live.ops]
    assert again.final == live.final and again.sim_seconds == live.sim_seconds and cell.finished


def test_a_recording_is_json_data(recorded):
    data = json.loads(recorded[1].read_text())
    assert data["format"] == "recall.sim.recording" and data["meta"] == {"seed": 1, "faults": []}
    assert data["steps"][0]["op"] == ["set_fixture", "fix_1", "cranfield"]


def test_a_divergent_op_is_refused_and_the_replay_stays_put(recording, nominal_items):
    cell = ReplayCell(recording)
    label, ops = nominal_items[0]
    cell.begin_task(1, label)
    with pytest.raises(ReplayDivergence, match=r"at op 1: recorded set_fixture\(fix_1,cranfield\) .* asked ascend"):
        cell.execute(("ascend",))
    assert isinstance(ReplayDivergence("x"), UnknownOperation) and cell.position == 0
    cell.begin_task(2, label)
    with pytest.raises(ReplayDivergence, match="in task 1 .* asked set_fixture.* in task 2"):
        cell.execute(ops[0])
    cell.begin_task(1, label)
    assert cell.execute(ops[0]).completed and cell.position == 1


def test_the_replay_ends_where_the_recording_does(recording, nominal_items):
    cell = ReplayCell(recording)
    run_task_ops(cell, nominal_items)
    with pytest.raises(ReplayDivergence, match="recording ends after 246 ops"):
        cell.execute(("ascend",))


def test_a_tampered_recording_fails_check_cell(recording, nominal_items):
    s = recording.steps[3]
    recording.steps[3] = dataclasses.replace(s, reading=dataclasses.replace(s.reading, ft=s.reading.ft[:14]))
    with pytest.raises(CellCheckError) as e:
        check_cell(lambda: ReplayCell(recording), nominal_items)
    assert e.value.check == "reading_ft_shape" and "14 x [6]" in str(e.value)


@pytest.mark.parametrize("text, message", [
    ("[1, 2]", "not a recall.sim.recording"),
    ('{"format": "recall.sim.recording", "version": 9}', "version 9"),
    ('{"format": "recall.sim.recording", "version": 1, "initial": {}, "steps": [{}]}', "malformed"),
    ("\x80pickle", "not JSON"),
])
def test_a_bad_recording_file_is_refused(tmp_path, text, message):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(RecordingError, match=message):
        ReplayCell.from_file(path)
