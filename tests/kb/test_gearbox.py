"""The second product, written as data alone (kb/products/gearbox*.kb):
planned optimally, simulated to completion, a fault diagnosed from the
readings and recovered, its faults diagnosed by the Cranfield-trained model."""
from __future__ import annotations

import json

import pytest

from recall.kb.planning.planner import astar, problem_of, validate
from recall.lang import writeq
from recall.repl.cli import main


def names(engine, goal: str, var: str = "X") -> set[str]:
    return {writeq(s[var]) for s in engine.solve_text(goal)}


def test_a_different_product(engine):
    comps = names(engine, "mate(gearbox, X, _, _, _, _)")
    parts = names(engine, "mate(gearbox, _, X, _, _, _)")
    tools = names(engine, "mate(gearbox, _, P, _, _, _), part_tool(P, X)")
    assert len(comps) == 10 and len(parts) == 6 and len(tools) == 3
    assert not comps & names(engine, "mate(cranfield, X, _, _, _, _)")
    assert not parts & names(engine, "mate(cranfield, _, X, _, _, _)")


def test_each_problem_sees_only_its_own_devices(engine, domain):
    gb, _ = problem_of(engine, domain, "gearbox")
    cf, _ = problem_of(engine, domain, "cranfield")
    gb_text, cf_text = " ".join(writeq(f) for f in gb.facts), " ".join(writeq(f) for f in cf.facts)
    assert "feeder_hs" in gb_text and "pal_3" in gb_text and "pal_4" in gb_text
    assert not any(d in gb_text for d in ("feeder_sp", "feeder_cb", "pal_1", "pal_2"))
    assert not any(d in cf_text for d in ("feeder_hs", "pal_3", "pal_4"))


def test_planned_optimally(engine, domain):
    init, goal = problem_of(engine, domain, "gearbox")
    r = astar(domain, init, goal, problem="gearbox")
    assert r.solved and r.optimal and r.length == 33 == r.initial_estimate
    assert validate(domain, init, r.plan, goal).ok


def test_simulated_to_completion(capsys):
    assert main(["sim", "--problem", "gearbox", "--json"]) == 0
    final = json.loads(capsys.readouterr().out)["final"]
    assert final["completed"] and len(final["assembled"]) == 10 and final["tool"] is None


def test_a_flawed_pinion_is_diagnosed_and_recovered(tmp_path, capsys):
    store = tmp_path / "episodes.sqlite"
    args = ["supervise", "--problem", "gearbox", "--store", str(store), "--json"]
    assert main(args + ["--fault", "defective:gr1@gr2", "--operator", "scripted"]) == 0
    data = json.loads(capsys.readouterr().out)
    (f,) = data["failures"]
    assert data["completed"] and data["belief_matches_sensors"]
    assert f["diagnosis"] == "defective_assembly(pn_o1,gr1,gearbox,fix_1)" and f["truth"] == ["defective:gr1@gr2"]
    assert f["recovered_by"] == "operator" and f["learned_episode"] == 1
    # the next gear-box with that failure: from the episode, no operator
    assert main(args + ["--fault", "defective:pn_o1@gr2", "--operator", "none", "--seed", "3"]) == 0
    (g,) = json.loads(capsys.readouterr().out)["failures"]
    assert g["recovered_by"] == "episode" and g["episode"] == 1


@pytest.mark.parametrize("fault, cls", [("defective:hs1@sh2", "defective_assembly"),
                                        ("defective:sc_o1@self", "defective_part"),
                                        ("jam:feeder_hs", "feeder_jam"),
                                        ("toolbreak:gp_3", "tool_failure")])
def test_the_cranfield_trained_model_diagnoses_gearbox_faults(capsys, fault, cls):
    assert main(["sim", "--problem", "gearbox", "--fault", fault, "--diagnose", "--json"]) == 1
    d = json.loads(capsys.readouterr().out)["diagnosis_detail"]
    assert d["class"] == cls and not d["unknown"]
