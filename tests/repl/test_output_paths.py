"""An output file that cannot be written is a usage error before any work,
whatever the permission bits say, and the check leaves nothing behind."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from recall.repl.output_paths import OutputPathError, writable

RECALL = [sys.executable, "-m", "recall"]
# /proc accepts no new files, even from root, though access() says it may.
UNWRITABLE = Path("/proc/recall-test-output")
needs_proc = pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="no /proc here")


def test_a_writable_path_is_checked_without_a_trace(tmp_path):
    out = tmp_path / "plot.png"
    assert writable(out, "--plot", (".png",)) == out
    assert not out.exists()
    out.write_bytes(b"kept")
    writable(out, "--plot", (".png",))
    assert out.read_bytes() == b"kept"


@pytest.mark.parametrize("name, words", [("x.gif", "expected a .png"), ("nodir/x.png", "no such directory"),
                                         ("folder.png", "is a directory")])
def test_suffix_directory_and_folder(tmp_path, name, words):
    (tmp_path / "folder.png").mkdir()
    with pytest.raises(OutputPathError, match=words):
        writable(tmp_path / name, "--plot", (".png",))


@needs_proc
def test_a_path_the_permission_bits_allow_but_the_system_refuses():
    with pytest.raises(OutputPathError, match="cannot be written"):
        writable(UNWRITABLE.with_suffix(".png"), "--render", (".png",))


@needs_proc
@pytest.mark.parametrize("args", [
    ["sim", "--render", f"{UNWRITABLE}.gif"],
    ["sim", "--plot-ft", f"{UNWRITABLE}.png"],
    ["plan", "--render", f"{UNWRITABLE}.png"],
    ["supervise", "--render", f"{UNWRITABLE}.gif"],
    ["campaign", "--products", "1", "--plot", f"{UNWRITABLE}.png"],
    ["demo", "--render", f"{UNWRITABLE}.png"],
    ["diagnose", "train", "--examples", "10", "--out", f"{UNWRITABLE}.kb"],
])
def test_every_command_refuses_an_unwritable_output_before_it_runs(args, tmp_path):
    r = subprocess.run(RECALL + args + (["--store", str(tmp_path / "s.sqlite")]
                                        if args[0] in ("supervise", "campaign", "demo") else []),
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "cannot be written" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "s.sqlite").exists()


def test_a_model_written_elsewhere_leaves_the_shipped_envelope_alone(tmp_path):
    from recall.kb.diagnosis.monitoring import ENVELOPE_FILE
    shipped = Path(ENVELOPE_FILE).read_bytes()
    r = subprocess.run(RECALL + ["diagnose", "train", "--examples", "10", "--nominal", "1",
                                 "--out", str(tmp_path / "m.kb")], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    assert Path(ENVELOPE_FILE).read_bytes() == shipped
    assert (tmp_path / "m.kb").exists() and (tmp_path / "m_envelope.kb").exists()
