"""What docs/new_product.md's sections 10-12 state about the cell, kept true:
the figures it quotes are the simulator's and the shipped model's, and its
situation file of the gear-box learns and recovers as it says."""
from __future__ import annotations

import json
from pathlib import Path

from recall.kb import KB_DIR
from recall.repl.cli import main

DATA = Path(__file__).resolve().parents[1] / "data"
DOC = (Path(__file__).resolve().parents[2] / "docs" / "new_product.md").read_text()


def test_the_figures_of_slot_spacing_and_press_depth_are_the_cells():
    from recall.sim import bodies
    assert bodies.FINGER_PROBE_RADIUS == 0.004 and "4 mm radius" in DOC
    assert bodies.GRASP_FRACTION == 0.6 and "60 % of its height" in DOC
    assert bodies.Z_STOP_FORCE == 30.0 and "passes 30 N" in DOC
    from recall.sim import readings
    assert readings.Z_STIFFNESS == 2.0e4 and "20 kN/m" in DOC
    model = (KB_DIR / "diagnosis_model.kb").read_text()
    assert "diagnosis_node(5, split(press_fraction, 0.537" in model and "above 0.54" in DOC
    assert "diagnosis_node(11, leaf(defective_assembly," in model


def test_the_tutorials_situation_learns_and_recovers_by_lookup(tmp_path, capsys):
    situation = str(DATA / "gearbox_pinion.kb")
    store = ["--store", str(tmp_path / "gb.sqlite")]
    assert main(["learn", situation, "--json"] + store) == 0
    assert json.loads(capsys.readouterr().out)["episode"] == 1
    assert main(["recover", situation, "--json"] + store) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["valid"] and data["length"] == 7 and data["reuse"] == "lookup" and data["optimal"]
    assert "valid plan of 7 steps (optimal)" in DOC
