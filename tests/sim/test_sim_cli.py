import argparse
import json

import pytest
from simtest_support import NOMINAL_PLAN

from recall.repl import cmd_sim


def parse(argv):
    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    cmd_sim.register(sub)
    return p.parse_args(["sim", *argv])


def test_malformed_fault_is_a_clear_error(capsys):
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--fault", "slip:twelve"]))
    err = capsys.readouterr().err
    assert rc == 2 and "slip:op=N" in err and "Traceback" not in err


def test_bad_render_suffix_and_missing_plan(capsys, tmp_path):
    assert cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--render", "x.bmp"])) == 2
    assert cmd_sim.run(parse(["--plan", str(tmp_path / "nope.json")])) == 2
    err = capsys.readouterr().err
    assert "png or .gif" in err and "cannot read plan" in err


def test_help_documents_fault_syntax():
    p = argparse.ArgumentParser()
    sub = p.add_subparsers()
    cmd_sim.register(sub)
    text = sub.choices["sim"].format_help()
    assert "defective:OBJ[@COMP]" in text and "obstacle:X,Y" in text and "slip:op=N" in text


def test_text_plan_file(tmp_path):
    f = tmp_path / "plan.txt"
    f.write_text("% a plan\nset_fixture_for_product(fix_1,cranfield).\n\nget_tool(scara,gp_1,tp_1)\n")
    assert cmd_sim.read_plan(str(f)) == ["set_fixture_for_product(fix_1,cranfield)", "get_tool(scara,gp_1,tp_1)"]


def _engine_ready():
    try:
        from recall.kb.cell_data import make_engine
        make_engine()
        return True
    except Exception:
        return False


needs_engine = pytest.mark.skipif(not _engine_ready(), reason="lang engine not available yet")


@needs_engine
def test_sim_json_runs_nominal_plan(capsys):
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--json"]))
    out = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert set(out) == {"ops", "sim_seconds", "wall_seconds", "rtf", "final"}
    assert len(out["ops"]) == 53 and all(o["completed"] for o in out["ops"])
    first = out["ops"][0]
    assert {"op", "elementary", "completed", "sensors", "ft"} <= set(first)
    assert all(len(o["ft"]) == 15 and all(len(s) == 6 for s in o["ft"]) for o in out["ops"])
    assert len(out["final"]["assembled"]) == 17


@needs_engine
def test_sim_json_stops_at_failure(capsys):
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--json", "--fault", "defective:sp1@cb1"]))
    out = json.loads(capsys.readouterr().out)
    assert rc == 1 and not out["ops"][-1]["completed"] and "cb1" in out["ops"][-1]["op"]
    assert out["ops"][-1]["elementary"][-1] == "press"


@pytest.mark.parametrize("plan_text, words", [
    ("set_fixture_for_product(fix_1,cranfield)\nhalt(7)\n", "plan.txt:2: no expansion for halt(7)"),
    ("repeat, fail\n", "plan.txt:1: no expansion for repeat,fail"),
    ("X\n", "plan.txt:1: 'X' is not ground"),
    ("get_tool(scara, T, tp_1)\n", "plan.txt:1:"),
    ("get_tool(scara, gp_1\n", "plan.txt:1: not a task operation"),
])
def test_plan_ops_are_data(tmp_path, capsys, plan_text, words):
    f = tmp_path / "plan.txt"
    f.write_text(plan_text)
    rc = cmd_sim.run(parse(["--plan", str(f)]))
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err


def test_json_plan_op_error_names_its_line(tmp_path, capsys):
    f = tmp_path / "plan.json"
    f.write_text('{"plan": [\n "set_fixture_for_product(fix_1,cranfield)",\n "halt(7)"\n]}')
    assert cmd_sim.run(parse(["--plan", str(f)])) == 2
    assert "plan.json:3: no expansion for halt(7)" in capsys.readouterr().err


@pytest.mark.parametrize("args, words", [
    (["--fault", "obstacle:0.1,0.1,size=nan"], "finite"),
    (["--fault", "obstacle:nan,nan"], "finite"),
    (["--fault", "obstacle:0.1,0.1,h=inf"], "finite"),
    (["--fault", "obstacle:0.1,0.1,size=5"], "at most"),
    (["--fault", "obstacle:3,0"], "off the table"),
    (["--fault", "defective:nosuchobj"], "no object or component 'nosuchobj'"),
    (["--fault", "defective:sp1@nosuchcomp"], "no component 'nosuchcomp'"),
    (["--fault", "slip:op=999"], "the plan has 53 task operations"),
    (["--fault", "collision:op=3,at=2"], "at must lie"),
    (["--fault", "toolbreak:gp_9"], "no tool 'gp_9'"),
    (["--fault", "jam:feeder_x"], "no feeder"),
])
def test_fault_arguments_are_checked_before_the_run(capsys, args, words):
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), *args]))
    err = capsys.readouterr().err
    assert rc == 2 and words in err and "Traceback" not in err


def test_render_and_plot_paths_are_checked_before_the_run(tmp_path, capsys):
    assert cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--render", str(tmp_path / "no" / "x.png")])) == 2
    assert cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--plot-ft", str(tmp_path / "x.svg")])) == 2
    assert cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--render", str(tmp_path)])) == 2
    err = capsys.readouterr().err
    assert "no such directory" in err and ".png file" in err and "directory" in err


def test_known_objects_and_fed_names_are_accepted(capsys):
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--json", "--fault", "defective:obj_1@peg1",
                            "--fault", "defective:peg_o5@self"]))
    assert rc == 1 and json.loads(capsys.readouterr().out)["ops"][-1]["op"].startswith("assemble(scara,gp_3,peg_o1")


def test_diagnose_json_and_plot(tmp_path, capsys):
    png = tmp_path / "ft.png"
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--json", "--diagnose", "--fault", "defective:sp1@cb1",
                            "--plot-ft", str(png)]))
    out = json.loads(capsys.readouterr().out)
    assert rc == 1
    assert out["failure"]["elementary"] == "press" and "expectation" in out["failure"]
    assert "cb1" in out["failure"]["op"]
    assert out["diagnosis"] == "defective_assembly(obj_1,sp1,cranfield,fix_1)"
    from PIL import Image
    assert Image.open(png).size[0] > 500


def test_diagnose_nominal_run_reports_no_failure(capsys):
    rc = cmd_sim.run(parse(["--plan", str(NOMINAL_PLAN), "--json", "--diagnose", "--seed", "9"]))
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["failure"] is None and out["diagnosis"] is None
