"""A command that prints through rich ends with 141 when its stdout is
closed (`recall plan | head -1`), as the commands that print plainly do; it
was rich's SystemExit(1), read as "no plan" / "not completed" (issue 28)."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest


@pytest.mark.parametrize("argv", [["plan"], ["supervise", "--operator", "none"]])
def test_a_closed_stdout_is_141(argv, tmp_path):
    read_end, write_end = os.pipe()
    os.close(read_end)                      # the reader is gone before the first line
    try:
        r = subprocess.run([sys.executable, "-m", "recall", *argv, *(["--store", str(tmp_path / "s.sqlite")]
                                                                     if argv[0] == "supervise" else [])],
                           stdout=write_end, stderr=subprocess.PIPE, text=True, timeout=300,
                           env=dict(os.environ, NO_COLOR="1"))
    finally:
        os.close(write_end)
    assert r.returncode == 141, r.stderr
    assert "Traceback" not in r.stderr and "no plan" not in r.stderr
