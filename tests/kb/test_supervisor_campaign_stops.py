"""Stops many-fault campaigns met (issue 27): three on products that could
be completed -- a lost part that came to rest where the fingers cannot take
it, a flawed seat of a shallow mate that the mate sensor read as home, a
part lost while being put down that came to rest in the way of the next
assembly -- and one where a part type truly ran out, reported as exit 1 and
not as "no recovery exists"."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from supervisor_support import wiring

from recall.kb.supervision.demonstrators import PlannerDemonstrator
from recall.kb.supervision.supervisor import REPEATED, Supervisor

DATA = Path(__file__).resolve().parents[1] / "data"


def supervise_cli(tmp_path, plan: str, faults: list[str], seed: int, store: str | None = None
                  ) -> subprocess.CompletedProcess:
    if store is not None:
        shutil.copy(DATA / store, tmp_path / "episodes.sqlite")
    cmd = [sys.executable, "-m", "recall.repl.cli", "supervise", "--plan", str(DATA / plan), "--seed", str(seed),
           "--operator", "planner", "--store", str(tmp_path / "episodes.sqlite"), "--json"]
    for f in faults:
        cmd += ["--fault", f]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, env={**os.environ, "RECALL_NO_CACHE": "1"})


def test_a_lost_part_the_gripper_cannot_take_is_given_up_for_a_spare(tmp_path):
    # a lock pin slips a third of the way out of the pallet and comes to rest
    # against a spacer peg in the pallet: picking it up fails as if an
    # intruder stood there, again after the intruder's removal (the remedy),
    # so the pin is given up and another lock pin from the pallet goes in
    p = supervise_cli(tmp_path, "cranfield_pins_last.plan", ["slip:op=22,at=0.33"], 100020)
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads(p.stdout)
    assert r["completed"] and r["belief_matches_sensors"]
    given = [f for f in r["failures"] if f["given_up"]]
    assert [f["given_up"] for f in given] == [["out_of_reach(p_o1)"]]
    assert "p_o1 given up" in p.stderr
    # the plan after the give-up takes another lock pin; the given-up
    # recovery is not learned (its steps were not what worked)
    assert any(s.startswith("pick_part_from_pallet(scara,gp_3,p_o") and "p_o1" not in s
               for s in given[0]["recovery_plan"])
    assert given[0]["learned_episode"] is None
    # a failure that comes back after its remedy is not remedied once more
    messages = [f["message"] for f in r["failures"]]
    assert any(m.startswith(REPEATED + " and its remedy") for m in messages)
    assert not any("too many failures" in m for m in messages)


@pytest.mark.parametrize("seed", [4, 6, 8])
def test_a_flawed_seat_of_a_shallow_mate_does_not_read_as_home(seed):
    # the lock pins' mates are 4 mm deep and the quill presses on 1.3 mm into
    # the contact: from a flaw low in the seat the held pin reached the mate
    # sensor's 0.5 mm, the belief check then called the recovery's first step
    # failed (these seeds stopped the product before the fix)
    w = wiring()
    c = w.cell(w.faults(["defective:sp2@p5"], "cranfield", None), seed)
    r = Supervisor(c, engine=w.engine, store=None, demonstrator=PlannerDemonstrator(), problem="cranfield").run()
    assert r.completed, r.stopped
    assert [f.diagnosis_class for f in r.failures] == ["defective_assembly"]
    assert r.failures[0].belief_matches_sensors


def test_a_part_type_that_runs_out_after_the_recoveries_is_no_recovery(tmp_path):
    # two of the five spacer pegs are defective, each replaced in turn from
    # the pallet: the product needs four, so the replan after the recoveries
    # finds none, and that is exit 5 naming the part, not exit 1
    p = supervise_cli(tmp_path, "cranfield_pegs_twice.plan",
                      ["defective:peg_o2@self", "collision:op=14,at=0.71", "defective:peg_o3@self"], 200033)
    assert p.returncode == 5, p.stderr[-2000:]
    r = json.loads(p.stdout)
    assert not r["completed"]
    assert "no recovery exists: no usable spacer_peg" in r["stopped"]
    assert all(f["recovered_by"] != "none" for f in r["failures"])


def test_a_loose_part_in_the_way_of_an_assembly_is_moved_when_the_remedy_fails(tmp_path):
    # a side plate slips while being put down and comes to rest against the
    # fixture; the next side plate's assembly meets it, reads as an intruder,
    # and the intruder's removal (the remedy) does not help: the loose parts
    # that may stand in the way are moved (obstruction_suspect/5), and the
    # product completes. The store holds what the campaign had learned by then
    # (`recall campaign --products 14 --faults-per-product 3 --seed 3`).
    p = supervise_cli(tmp_path, "cranfield_plate_dropped.plan",
                      ["slip:op=30,at=0.26", "collision:op=32,at=0.32", "slip:op=27,at=0.22"], 300024,
                      store="episodes_campaign_k3_seed3.sqlite")
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads(p.stdout)
    assert r["completed"] and r["belief_matches_sensors"]
    moved = [f for f in r["failures"] if "loose parts that may stand in the way are moved first" in f["message"]]
    assert len(moved) == 1 and moved[0]["recovered_by"] == "planner"
    assert moved[0]["learned_episode"] is None
