"""`recall diagnose train` writes its model and envelope only where it is
told, as a pair: both or neither, never half a file, never the shipped
ones by default (issue 28, item 4)."""
from __future__ import annotations

import errno
import os
from pathlib import Path

import pytest

from recall.repl.cli import main
from recall.repl.cmd_diagnose import PairWriteError, write_pair


def _shipped() -> dict[str, bytes]:
    from recall.kb.diagnosis import ENVELOPE_FILE, MODEL_FILE
    return {str(p): Path(p).read_bytes() for p in (MODEL_FILE, ENVELOPE_FILE)}


def test_train_without_out_is_exit_2_and_the_shipped_files_stay(capsys):
    before = _shipped()
    with pytest.raises(SystemExit) as info:
        main(["diagnose", "train", "--examples", "10", "--nominal", "1"])
    assert info.value.code == 2 and "--out" in capsys.readouterr().err
    assert _shipped() == before


def _pair(tmp_path):
    m, e = tmp_path / "m.kb", tmp_path / "e.kb"
    m.write_text("old model\n")
    e.write_text("old envelope\n")
    os.chmod(m, 0o640)
    return m, e


def test_a_pair_is_written_whole_with_the_targets_modes(tmp_path):
    m, e = _pair(tmp_path)
    write_pair([(e, "new envelope\n"), (m, "new model\n")])
    assert (m.read_text(), e.read_text()) == ("new model\n", "new envelope\n")
    assert m.stat().st_mode & 0o777 == 0o640
    assert sorted(os.listdir(tmp_path)) == ["e.kb", "m.kb"]


@pytest.mark.parametrize("fail", ["fsync", "replace"])
def test_a_failure_before_the_renames_changes_neither_file(tmp_path, monkeypatch, fail):
    m, e = _pair(tmp_path)
    real = getattr(os, fail)
    calls = []

    def failing(*a):
        calls.append(a)
        if len(calls) == (2 if fail == "fsync" else 1):
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*a)
    monkeypatch.setattr(os, fail, failing)
    with pytest.raises(PairWriteError) as info:
        write_pair([(e, "new envelope\n"), (m, "new model\n")])
    assert "No space left on device" in str(info.value) and "nothing was written" in str(info.value)
    assert (m.read_text(), e.read_text()) == ("old model\n", "old envelope\n")
    assert sorted(os.listdir(tmp_path)) == ["e.kb", "m.kb"]


def test_train_on_a_full_disk_is_exit_2_and_changes_nothing(tmp_path, monkeypatch, capsys):
    m, e = _pair(tmp_path)
    before = _shipped()
    real = os.fsync
    calls = []

    def full(fd):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(fd)
    monkeypatch.setattr(os, "fsync", full)
    rc = main(["diagnose", "train", "--examples", "10", "--nominal", "1", "--out", str(m), "--envelope", str(e)])
    err = capsys.readouterr().err
    assert rc == 2 and f"cannot write {m}: No space left on device; nothing was written" in err, err
    assert "Traceback" not in err and "internal error" not in err
    assert (m.read_text(), e.read_text()) == ("old model\n", "old envelope\n")
    assert sorted(os.listdir(tmp_path)) == ["e.kb", "m.kb"]
    assert _shipped() == before


def test_out_and_envelope_naming_one_file_is_exit_2(tmp_path, capsys):
    m = tmp_path / "m.kb"
    assert main(["diagnose", "train", "--examples", "10", "--out", str(m), "--envelope", str(m)]) == 2
    assert "name the same file" in capsys.readouterr().err and not m.exists()
