"""Classic programs give the same output under `recall run` and `swipl`.

Skipped when swipl is absent; .ci/run installs swi-prolog-nox so CI runs it.
Variable names (`_123` vs `_G456`) are the only text normalised.
"""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

PROGRAMS = sorted((Path(__file__).parent / "programs").glob("*.pl"))
SWIPL = shutil.which("swipl")
_VAR = re.compile(r"_G?\d+")


def _run(cmd: list[str]) -> tuple[int, str]:
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    return proc.returncode, _VAR.sub("_V", proc.stdout)


@pytest.mark.skipif(SWIPL is None, reason="swipl not installed (apt-get install swi-prolog-nox)")
@pytest.mark.parametrize("program", PROGRAMS, ids=lambda p: p.stem)
def test_same_output_as_swipl(program):
    rc_recall, out_recall = _run([sys.executable, "-m", "recall.repl.cli", "run", str(program), "-g", "main"])
    rc_swi, out_swi = _run([SWIPL, "-g", "main", "-t", "halt", str(program)])
    assert out_recall == out_swi
    assert rc_recall == rc_swi


def test_programs_exist():
    assert len(PROGRAMS) >= 5
