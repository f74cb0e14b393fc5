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
