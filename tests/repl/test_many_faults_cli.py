"""Several faults per product from the command line (issue 27): the
reproduction `recall supervise --fault defective:sft1@lv1 --fault
toolbreak:gp_3 --operator planner` completes; `recall campaign
--faults-per-product K` (K >= 1)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from recall.repl.cli import main


def recall(*args: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.run([sys.executable, "-m", "recall", *args], capture_output=True, text=True, env=env,
                          timeout=600)


def test_a_tool_failure_after_a_replaced_shaft_is_recovered(tmp_path):
    r = recall("supervise", "--fault", "defective:sft1@lv1", "--fault", "toolbreak:gp_3", "--operator", "planner",
               "--store", str(tmp_path / "s.sqlite"), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["completed"] and data["stopped"] is None
    assert [f["diagnosis"] for f in data["failures"]] == ["defective_assembly(sft_o1,sft1,cranfield,fix_1)",
                                                          "tool_failure(gp_3)"]
    assert all(f["belief_matches_sensors"] for f in data["failures"])


@pytest.mark.parametrize("k", ["0", "-1"])
def test_faults_per_product_below_1_is_exit_2(capsys, k):
    assert main(["campaign", "--products", "2", "--faults-per-product", k, "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and f"--faults-per-product must be at least 1, not {k}" in out.err


def test_a_campaign_with_two_faults_per_product(tmp_path: Path):
    r = recall("campaign", "--products", "3", "--faults-per-product", "2", "--seed", "1", "--json",
               "--store", str(tmp_path / "s.sqlite"))
    assert r.returncode in (0, 1), r.stderr
    data = json.loads(r.stdout)
    assert data["crashes"] == 0 and data["faults_injected"] == 6
    assert all(len(run["faults"]) == 2 for run in data["runs"])
    # the second fault is the collision timed for the recovery of the first
    assert all(run["faults"][1].startswith("collision:op=") for run in data["runs"])
    assert data["completed"] + data["no_recovery"] == 3
    ok, n = data["belief_matches_after_recoveries"]
    assert ok == n
    again = recall("campaign", "--products", "3", "--faults-per-product", "2", "--seed", "1", "--json",
                   "--store", str(tmp_path / "t.sqlite"))
    assert [run["faults"] for run in json.loads(again.stdout)["runs"]] == [run["faults"] for run in data["runs"]]
