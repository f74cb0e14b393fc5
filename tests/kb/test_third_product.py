"""The third product, a mains plug written from docs/new_product.md alone as
test data (tests/data/plug.kb, plug_layout.kb; not shipped): it passes the
product check, plans optimally, simulates to completion, and under the
supervisor a defective part is diagnosed, recovered and learned, then
recovered from the episode; bench/campaign.py runs it."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from recall.kb.load import load_engine
from recall.kb.planning.planner import astar, domain_for, problem_of, validate
from recall.lang import writeq
from recall.repl.cli import main

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data"
KB = [str(DATA / "plug.kb"), str(DATA / "plug_layout.kb")]
KB_ARGS = [a for f in KB for a in ("--kb", f)] + ["--problem", "plug"]


@pytest.fixture(scope="module")
def plug_engine():
    return load_engine(KB)


def test_its_own_components_part_types_and_devices(plug_engine):
    def names(goal: str) -> set[str]:
        return {writeq(s["X"]) for s in plug_engine.solve_text(goal)}
    comps = names("mate(plug, X, _, _, _, _)")
    assert comps == {"pb1", "ep1", "lp1", "np1", "cg1", "fz1", "pc1", "cs1"}
    assert len(names("mate(plug, _, X, _, _, _)")) == 7
    assert names("mate(plug, _, P, _, _, _), part_tool(P, X)") == {"gp_1", "gp_2", "gp_3"}
    for other in ("cranfield", "gearbox"):       # contacts have no product argument: no shared names
        assert not comps & names(f"mate({other}, X, _, _, _, _)")


def test_planned_optimally(plug_engine):
    domain = domain_for(plug_engine)
    init, goal = problem_of(plug_engine, domain, "plug")
    r = astar(domain, init, goal, problem="plug")
    assert r.solved and r.optimal and r.length == 31 == r.initial_estimate
    assert validate(domain, init, r.plan, goal).ok
    ops = [writeq(op) for op in r.plan]
    assert sum(op.startswith("assemble(") for op in ops) == 8
    assert not any(d in " ".join(ops) for d in ("feeder_sp", "feeder_hs", "pal_1", "pal_3"))


def test_simulated_to_completion(capsys):
    assert main(["sim", *KB_ARGS, "--json"]) == 0
    final = json.loads(capsys.readouterr().out)["final"]
    assert final["completed"] and len(final["assembled"]) == 8 and final["tool"] is None


def test_a_defective_screw_is_recovered_learned_and_recovered_again(tmp_path, capsys):
    store = ["--store", str(tmp_path / "plug.sqlite")]
    assert main(["supervise", *KB_ARGS, "--fault", "defective:cs_o1@self", "--operator", "planner",
                 "--json", *store]) == 0
    data = json.loads(capsys.readouterr().out)
    (f,) = data["failures"]
    assert data["completed"] and data["belief_matches_sensors"]
    assert f["diagnosis"] == "defective_part(cs_o1)" and f["truth"] == ["defective:cs_o1@self"]
    assert f["recovered_by"] == "planner" and f["learned_episode"] == 1
    # the next plug with that failure, on another seed and with no operator: from the episode
    assert main(["supervise", *KB_ARGS, "--fault", "defective:cs_o1@self", "--operator", "none", "--seed", "3",
                 "--json", *store]) == 0
    (g,) = json.loads(capsys.readouterr().out)["failures"]
    assert g["recovered_by"] == "episode" and g["episode"] == 1


def test_the_bench_campaign_runs_it():
    out = subprocess.run([sys.executable, str(ROOT / "bench" / "campaign.py"), *KB_ARGS, "--products", "2",
                          "--seeds", "1", "--faults", "defective", "--json"],
                         capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    *seeds, total = [json.loads(line) for line in out.stdout.splitlines()]
    assert total["problem"] == "plug" and seeds[0]["problem"] == "plug"
    assert total["total"]["products"] == 2 and total["total"]["completed"] == 2
