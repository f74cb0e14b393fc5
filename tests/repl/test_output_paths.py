"""An output file that cannot be written is a usage error before any work,
whatever the permission bits say, and the check leaves nothing behind."""
from __future__ import annotations

import os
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


def test_a_symlink_or_a_special_file_is_refused_and_nothing_is_made(tmp_path):
    target = tmp_path / "elsewhere" / "target.png"
    target.parent.mkdir()
    link = tmp_path / "link.png"
    link.symlink_to(target)                  # dangling
    with pytest.raises(OutputPathError, match="symbolic link"):
        writable(link, "--plot", (".png",))
    assert link.is_symlink() and not target.exists()
    target.write_bytes(b"theirs")            # a link to an existing file: refused too
    with pytest.raises(OutputPathError, match="symbolic link"):
        writable(link, "--plot", (".png",))
    assert target.read_bytes() == b"theirs"
    fifo = tmp_path / "pipe.png"
    os.mkfifo(fifo)
    with pytest.raises(OutputPathError, match="not a regular file"):
        writable(fifo, "--plot", (".png",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere", "link.png", "pipe.png"]


@pytest.mark.parametrize("args", [
    ["campaign", "--products", "1", "--plot", "{link}.png"],
    ["sim", "--plot-ft", "{link}.png"],
    ["sim", "--render", "{link}.gif"],
    ["plan", "--render", "{link}.png"],
    ["supervise", "--render", "{link}.gif"],
    ["demo", "--render", "{link}.png"],
    ["diagnose", "train", "--examples", "10", "--out", "{link}.kb"],
])
def test_a_dangling_symlink_output_is_refused_before_the_run(args, tmp_path):
    suffix = args[-1].rsplit(".", 1)[1]
    target = tmp_path / "elsewhere" / f"target.{suffix}"
    target.parent.mkdir()
    link = tmp_path / f"out.{suffix}"
    link.symlink_to(target)
    argv = [a.replace("{link}", str(link.with_suffix(""))) for a in args]
    r = subprocess.run(RECALL + argv + (["--store", str(tmp_path / "s.sqlite")]
                                        if args[0] in ("supervise", "campaign", "demo") else []),
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert "symbolic link" in r.stderr and "Traceback" not in r.stderr
    assert link.is_symlink() and not target.exists() and not (tmp_path / "s.sqlite").exists()


def test_outputs_are_written_by_a_rename_never_through_a_link(tmp_path):
    from recall.sim.output import write_replacing
    out = tmp_path / "x.png"
    out.write_bytes(b"old")
    out.chmod(0o640)

    def fail(tmp):
        tmp.write_bytes(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        write_replacing(out, fail)
    assert out.read_bytes() == b"old" and [p.name for p in tmp_path.iterdir()] == ["x.png"]
    write_replacing(out, lambda tmp: tmp.write_bytes(b"new"))
    assert out.read_bytes() == b"new" and out.stat().st_mode & 0o777 == 0o640
    target = tmp_path / "target"
    target.write_bytes(b"theirs")
    link = tmp_path / "planted.png"           # a link planted after the check
    link.symlink_to(target)
    write_replacing(link, lambda tmp: tmp.write_bytes(b"mine"))
    assert target.read_bytes() == b"theirs" and not link.is_symlink() and link.read_bytes() == b"mine"


def test_a_rendered_picture_is_whole_and_has_the_usual_mode(tmp_path):
    out = tmp_path / "plan.png"
    r = subprocess.run(RECALL + ["plan", "--render", str(out)], capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask
    assert [p.name for p in tmp_path.iterdir()] == ["plan.png"]
