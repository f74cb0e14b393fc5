"""What a command imports is what it runs: `recall plan` and `recall recover`
load no prompt-toolkit, matplotlib, scikit-learn or pymunk (each costs tens
to hundreds of milliseconds of start-up a user waits for)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

SITUATION = Path(__file__).parents[2] / "kb" / "situations" / "shaft_lever.kb"
HEAVY = ("prompt_toolkit", "matplotlib", "sklearn", "pymunk")


def imported(tmp_path, *args: str) -> set[str]:
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "recall", *args], capture_output=True,
                       text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return {m.group(1).split(".")[0] for m in re.finditer(r"^import time:\s+\d+ \|\s+\d+ \| *(\S+)$", r.stderr,
                                                        re.M)}


@pytest.mark.parametrize("args", [("plan", "--json"),
                                  ("recover", str(SITUATION), "--json", "--store", "episodes.sqlite")])
def test_plan_and_recover_load_none_of_the_heavy_packages(tmp_path, args):
    loaded = imported(tmp_path, *args)
    assert "recall" in loaded                       # the probe itself works
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_probe_sees_a_heavy_import(tmp_path):
    """The same probe on a command that needs the simulator finds pymunk."""
    assert "pymunk" in imported(tmp_path, "sim", "--json")
