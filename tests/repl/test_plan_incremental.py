"""A --plan file is checked op by op as it is read (issue 28): a bad op 54 is
reported as op 54 without the ops after it being parsed. The ops after it are
garbage here, so a reader that parsed the whole file first would report
line 55 instead, and the parser is counted to show it stopped at op 54."""
from __future__ import annotations

import json

import pytest

from recall.kb.planning import plan_problem
from recall.repl.cli import main

AFTER = 200_000


@pytest.fixture(scope="module")
def nominal():
    return [str(op) for op in plan_problem("cranfield").plan]


def write_plan(tmp_path, nominal, bad, as_json=False):
    assert len(nominal) == 53
    ops = nominal + [bad] + ["((( garbage"] * AFTER
    path = tmp_path / ("plan.json" if as_json else "plan.txt")
    path.write_text(json.dumps({"plan": ops}) if as_json else "\n".join(ops) + "\n")
    return path


def counting(monkeypatch, module, name):
    calls = []
    real = getattr(module, name)

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(module, name, counted)
    return calls


@pytest.mark.parametrize("extra", [[], ["--diagnose"]])
def test_sim_reports_op_54_without_parsing_the_rest(tmp_path, capsys, monkeypatch, nominal, extra):
    import recall.kb as kb
    calls = counting(monkeypatch, kb, "parse_op")
    path = write_plan(tmp_path, nominal, "frobnicate(x)")
    assert main(["sim", "--plan", str(path), *extra]) == 2
    err = capsys.readouterr().err
    assert f"{path}:54: no expansion for frobnicate(x)" in err and ":55:" not in err
    assert len(calls) <= 60


def test_sim_diagnose_checks_each_op_in_the_state_as_it_comes(tmp_path, capsys, nominal):
    # op 54 parses and expands, but the tool it stores is not held: the state check says so
    path = write_plan(tmp_path, nominal, "store_tool(scara,gp_1,tp_1)")
    assert main(["sim", "--plan", str(path), "--diagnose"]) == 2
    err = capsys.readouterr().err
    assert "--diagnose needs a valid plan: step 54 store_tool(scara,gp_1,tp_1)" in err and ":55:" not in err


def test_json_plan_lines_are_counted_incrementally(tmp_path, capsys, nominal):
    path = tmp_path / "plan.json"
    path.write_text('{"plan": [\n' + ",\n".join(json.dumps(op) for op in nominal + ["frobnicate(x)"]) + "\n]}\n")
    assert main(["sim", "--plan", str(path)]) == 2
    assert f"{path}:55: no expansion for frobnicate(x)" in capsys.readouterr().err


@pytest.mark.parametrize("as_json", [False, True])
def test_supervise_reports_step_54_without_parsing_the_rest(tmp_path, capsys, monkeypatch, nominal, as_json):
    import recall.kb.supervision.supervisor as supervisor
    calls = counting(monkeypatch, supervisor, "parse_op")
    path = write_plan(tmp_path, nominal, "frobnicate(x)", as_json)
    store = tmp_path / "s.sqlite"
    assert main(["supervise", "--plan", str(path), "--store", str(store), "--operator", "none"]) == 2
    err = capsys.readouterr().err
    assert "plan step 54 frobnicate(x): no operator frobnicate/1" in err and "syntax error" not in err
    assert len(calls) <= 60 and not store.exists()


def test_lines_are_split_as_str_splitlines_does():
    import random

    from recall.repl.cmd_sim import _lines
    rng = random.Random(28)
    chars = "ab %.\n\r\x0b\x0c\x1c\x85\u2028"
    for _ in range(3000):
        text = "".join(rng.choice(chars) for _ in range(rng.randint(0, 40)))
        for chunk in (1, 2, 3, 7, 1 << 16):
            assert list(_lines(text, chunk)) == text.splitlines(), (text, chunk)


def test_supervise_reads_an_unreadable_plan_before_anything(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    assert main(["supervise", "--plan", str(tmp_path / "nope.txt"), "--store", str(store)]) == 2
    assert "cannot read plan" in capsys.readouterr().err and not store.exists()
