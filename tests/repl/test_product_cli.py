"""The product is a choice of every command that runs one: --problem (default:
the kb's default_problem/1) and --kb FILE for a product of one's own."""
from __future__ import annotations

import json

from recall.repl.cli import main
from tests.repl.product_support import renamed_gearbox


def test_campaign_and_supervise_name_an_unknown_problem(tmp_path, capsys):
    for cmd in (["campaign", "--products", "1"], ["supervise", "--operator", "none"]):
        code = main(cmd + ["--problem", "nope", "--store", str(tmp_path / "s.sqlite")])
        err = capsys.readouterr().err
        assert code == 2 and "no product 'nope' to assemble (known problems: cranfield" in err
        assert not (tmp_path / "s.sqlite").exists()


def test_sim_without_a_problem_runs_the_default_one(capsys):
    assert main(["sim", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["final"]["completed"] and "sp2" in data["final"]["assembled"]


def test_sim_reads_an_extra_kb_file(tmp_path, capsys):
    extra = tmp_path / "spot.kb"
    extra.write_text("table_spot(ts_extra, 0.9, 0.9).\n")
    assert main(["sim", "--kb", str(extra), "--json"]) == 2
    assert f"{extra}:1: table spot ts_extra at (0.900, 0.900): out of the reach" in capsys.readouterr().err


def test_diagnose_eval_names_an_unknown_problem(capsys):
    assert main(["diagnose", "eval", "--problem", "nope", "--examples", "1"]) == 2
    assert "unknown problem 'nope'" in capsys.readouterr().err


# --- learn, recover and diagnose take --kb: a product of one's own (a copy of
# the gear-box, renamed so that it loads beside the shipped one)
def own_product(tmp_path) -> list[str]:
    return renamed_gearbox(tmp_path, "gbx", "gbx")


OWN_SITUATION = """\
failure_situation(gbx_pinion, gbx,
    defective_assembly(pn_o1, x_gr1, gbx, fix_1),
    assemble(scara, gp_2, sg_o1, x_gr2, spur_gear, gbx, fix_1)).
plan_before_failure(gbx_pinion, gbx, [
    feed_part(feeder_hs, obj_1, housing),
    set_fixture_for_product(fix_1, gbx),
    feed_pallet(pal_3, pal_sys),
    get_tool(scara, gp_1, tp_1),
    pick_part_from_feeder(scara, gp_1, obj_1, housing, feeder_hs),
    assemble(scara, gp_1, obj_1, x_hs1, housing, gbx, fix_1),
    store_tool(scara, gp_1, tp_1),
    get_tool(scara, gp_2, tp_2),
    pick_part_from_pallet(scara, gp_2, sh_o1, gear_shaft, pal_3, pal_sys),
    assemble(scara, gp_2, sh_o1, x_sh1, gear_shaft, gbx, fix_1),
    pick_part_from_pallet(scara, gp_2, pn_o1, pinion, pal_3, pal_sys),
    assemble(scara, gp_2, pn_o1, x_gr1, pinion, gbx, fix_1),
    pick_part_from_pallet(scara, gp_2, sh_o2, gear_shaft, pal_3, pal_sys),
    assemble(scara, gp_2, sh_o2, x_sh2, gear_shaft, gbx, fix_1),
    pick_part_from_pallet(scara, gp_2, sg_o1, spur_gear, pal_3, pal_sys)
]).
recovery_demonstration(gbx_pinion, [
    place_part_in_pallet(scara, gp_2, sg_o1, spur_gear, pal_3, pal_sys),
    disassemble(scara, gp_2, pn_o1, x_gr1, pinion, gbx, fix_1),
    putdown_object(scara, gp_2, pn_o1),
    pick_part_from_pallet(scara, gp_2, pn_o2, pinion, pal_3, pal_sys),
    assemble(scara, gp_2, pn_o2, x_gr1, pinion, gbx, fix_1),
    pick_part_from_pallet(scara, gp_2, sg_o1, spur_gear, pal_3, pal_sys),
    assemble(scara, gp_2, sg_o1, x_gr2, spur_gear, gbx, fix_1)
]).
"""


def test_learn_and_recover_a_situation_of_a_product_given_by_kb(tmp_path, capsys):
    kb = own_product(tmp_path)
    situation = tmp_path / "gbx_pinion.kb"
    situation.write_text(OWN_SITUATION)
    store = ["--store", str(tmp_path / "s.sqlite")]
    # without its kb the product is unknown: the situation names a problem no file defines
    assert main(["learn", str(situation)] + store) != 0
    capsys.readouterr()
    assert main(["learn", str(situation), "--json"] + kb + store) == 0
    assert json.loads(capsys.readouterr().out)["episode"] == 1
    assert main(["recover", str(situation), "--json", "--require-episode"] + kb + store) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["valid"] and data["episode"] == 1 and data["plan"][-1].startswith("assemble(scara,gp_2,sg_o1,x_gr2")


def test_diagnose_eval_runs_a_product_given_by_kb(tmp_path, capsys):
    kb = own_product(tmp_path)
    assert main(["diagnose", "eval", "--problem", "gbx", "--examples", "2", "--json"]) == 2
    assert "unknown problem 'gbx'" in capsys.readouterr().err
    assert main(["diagnose", "eval", "--problem", "gbx", "--examples", "2", "--json"] + kb) == 0
    assert json.loads(capsys.readouterr().out)["examples"] == 2


def test_a_bad_kb_path_is_exit_2_for_learn_recover_and_diagnose(tmp_path, capsys):
    situation = tmp_path / "gbx_pinion.kb"
    situation.write_text(OWN_SITUATION)
    missing = str(tmp_path / "nowhere.kb")
    store = tmp_path / "s.sqlite"
    for cmd in (["learn", str(situation), "--store", str(store)], ["recover", str(situation), "--store", str(store)],
                ["diagnose", "eval", "--examples", "1"], ["diagnose", "train", "--examples", "10",
                                                          "--out", str(tmp_path / "m.kb")]):
        assert main(cmd + ["--kb", missing]) == 2, cmd
        err = capsys.readouterr().err
        assert "nowhere.kb" in err and "Traceback" not in err
    assert not store.exists() and not (tmp_path / "m.kb").exists()


def test_pddl_of_a_situation_reads_the_kb_too(tmp_path, capsys):
    kb = own_product(tmp_path)
    situation = tmp_path / "gbx_pinion.kb"
    situation.write_text(OWN_SITUATION)
    out = tmp_path / "pddl"
    assert main(["pddl", str(out), "--situation", str(situation)] + kb) == 0
    assert "x_gr2" in (out / "problem.pddl").read_text()


def test_demo_list_files_names_the_shipped_files_and_runs_nothing(tmp_path, capsys, monkeypatch):
    from pathlib import Path

    import recall.repl.cmd_demo as cmd_demo
    monkeypatch.setattr(cmd_demo, "_demo", lambda *a, **k: 1 / 0)
    assert main(["demo", "--list-files"]) == 0
    paths = capsys.readouterr().out.split()
    assert all(Path(p).is_absolute() and Path(p).is_file() for p in paths)
    names = {Path(p).parent.name + "/" + Path(p).name for p in paths}
    assert {"situations/fig4_defective_sp1.kb", "demonstrations/gearbox.kb", "products/gearbox_layout.kb"} <= names
    assert main(["demo", "--list-files", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"products", "demonstrations", "situations"} and sorted(sum(data.values(), [])) == sorted(paths)
    fig4 = next(p for p in paths if p.endswith("fig4_defective_sp1.kb"))
    assert main(["learn", fig4, "--store", str(tmp_path / "s.sqlite"), "--json"]) == 0


def test_learn_help_points_at_shipped_docs_only(capsys):
    import pytest
    with pytest.raises(SystemExit):
        main(["learn", "--help"])
    out = capsys.readouterr().out
    assert "DESIGN.md" not in out and "failure_situation(Id, Problem, Diagnosis, FailedOp)." in out
