"""PDDL export (accepted by Fast Downward and pyperplan when installed), CLI commands, bad kb input."""
import argparse
import glob
import json
import os
import shutil
import subprocess
import sys

import pytest

from recall.kb.planning.pddl import plan_from_pddl, write_pddl
from recall.kb.planning.planner import validate


def _fd():
    for base in sys.path:
        for p in glob.glob(os.path.join(base, "up_fast_downward", "downward", "fast-downward.py")):
            return p
    return None


def cli(*argv):
    from recall.repl import cmd_pddl, cmd_plan
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers()
    cmd_plan.register(sub)
    cmd_pddl.register(sub)
    args = ap.parse_args(list(argv))
    return args.func(args)


def test_pddl_files(engine, tmp_path):
    dom, prob = write_pddl(engine, "cranfield", str(tmp_path))
    d = dom.read_text()
    assert ":adl" in d and "forall" in d and "(:action assemble" in d and "(:action feed_part" in d
    p = prob.read_text()
    assert "(fresh obj_3)" in p and "(fresh obj_4)" not in p and "(assembled p6 cranfield fix_1)" in p
    dom, prob = write_pddl(engine, "cranfield", str(tmp_path / "s"), strips=True)
    d = dom.read_text()
    assert "forall" not in d and "(not (assembled" not in d.split(":effect")[0] and "assemble__peg1" in d


@pytest.mark.skipif(_fd() is None, reason="Fast Downward (pip install up-fast-downward) not installed")
def test_fast_downward_plan_validates(engine, domain, tmp_path):
    write_pddl(engine, "cranfield", str(tmp_path))
    out = subprocess.run([sys.executable, _fd(), "--alias", "lama-first", "domain.pddl", "problem.pddl"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stdout[-2000:]
    plan = plan_from_pddl((tmp_path / "sas_plan").read_text().splitlines())
    assert len(plan) >= 53
    assert validate(domain, "cranfield", plan).ok


@pytest.mark.skipif(shutil.which("pyperplan") is None, reason="pyperplan not installed")
def test_pyperplan_on_strips_export(small_engine, small_domain, tmp_path):
    from recall.kb.planning.planner import problem_of
    write_pddl(small_engine, "tiny1", str(tmp_path), strips=True)
    out = subprocess.run(["pyperplan", "-H", "hff", "-s", "gbf", "domain.pddl", "problem.pddl"],
                         cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    plan = plan_from_pddl((tmp_path / "problem.pddl.soln").read_text().splitlines())
    init, goal = problem_of(small_engine, small_domain, "tiny1")
    assert validate(small_domain, init, plan, goal).ok


def test_cli_plan_json(capsys):
    assert cli("plan", "--json") == 0
    data = json.loads(capsys.readouterr().out)
    assert set(data) == {"problem", "plan", "length", "cost", "optimal", "expanded", "generated", "seconds",
                         "heuristic"}
    assert data["length"] == 53 and data["optimal"] is True
    assert any(op == "set_fixture_for_product(fix_1,cranfield)" for op in data["plan"])


def test_cli_plan_table(capsys):
    assert cli("plan") == 0
    out = capsys.readouterr().out
    assert "53 operations" in out and "optimal" in out


def test_cli_unknown_problem(capsys):
    assert cli("plan", "--problem", "nope") == 2
    err = capsys.readouterr().err
    assert "unknown problem 'nope'" in err and "cranfield" in err and "Traceback" not in err
    assert cli("pddl", "/tmp/never", "--problem", "nope") == 2


BAD_SLOT = """
Frame: bad_op {
isa: tasklevel_operator
op_cost: 1
op_functionality: [ bad_op(X), [], [], [robot_free(X)], [robot_free(X)] ]
colour: red
}
"""

BAD_FUNC = """
Frame: bad_op {
isa: tasklevel_operator
op_cost: 1
op_functionality: [ bad_op(X), [], [robot_free(X)] ]
}
"""

BAD_DEL = """
Frame: bad_op {
isa: tasklevel_operator
op_functionality: [ bad_op(X), [], [], [flying(X)], [robot_free(X)] ]
}
"""


@pytest.mark.parametrize("text,expect,line", [
    (BAD_SLOT, "unknown slot 'colour'", 6),
    (BAD_FUNC, "malformed op_functionality", 5),
    (BAD_DEL, "not a declared fluent", 4),
])
def test_bad_operator_frames(tmp_path, capsys, text, expect, line):
    f = tmp_path / "bad.kb"
    f.write_text(text)
    assert cli("plan", "--kb", str(f)) == 2
    err = capsys.readouterr().err
    assert expect in err and f"{f}:{line}:" in err and "Traceback" not in err


def test_bad_kb_syntax(tmp_path, capsys):
    f = tmp_path / "broken.kb"
    f.write_text("mate(cranfield, x\n")
    assert cli("plan", "--kb", str(f)) == 2
    err = capsys.readouterr().err
    assert str(f) in err and "Traceback" not in err
