"""The linter is part of the test command: unused imports, unsorted imports
and the pyflakes family fail the suite (settings in pyproject.toml)."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_is_clean():
    ruff = shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it is in the dev extra)")
    r = subprocess.run([ruff, "check", "--no-cache", str(ROOT)], capture_output=True, text=True, cwd=ROOT)
    sys.stdout.write(r.stdout)
    assert r.returncode == 0, r.stdout + r.stderr
