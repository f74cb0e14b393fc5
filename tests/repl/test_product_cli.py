"""The product is a choice of every command that runs one: --problem (default:
the kb's default_problem/1) and --kb FILE for a product of one's own."""
from __future__ import annotations

import json

from recall.repl.cli import main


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
