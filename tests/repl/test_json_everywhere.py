"""--json on every command, `recall demo` included."""
from __future__ import annotations

import argparse
import json

from recall.repl.cli import build_parser, main


def leaf_parsers(parser: argparse.ArgumentParser, prefix: str = "") -> dict[str, argparse.ArgumentParser]:
    out = {}
    subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subs:
        return {prefix.strip(): parser}
    for name, p in subs[0].choices.items():
        out.update(leaf_parsers(p, f"{prefix} {name}"))
    return out


def test_every_command_and_subcommand_has_json():
    leaves = leaf_parsers(build_parser())
    lacking = {name for name, p in leaves.items() if not any("--json" in a.option_strings for a in p._actions)}
    assert not lacking, lacking
    assert {"run", "pddl", "plan", "sim", "supervise", "campaign", "diagnose train", "diagnose eval",
            "demo"} <= set(leaves)


def test_run_json_reports_the_output_and_the_outcome(tmp_path, capsys):
    prog = tmp_path / "p.pl"
    prog.write_text("main :- write(hello), nl.\n")
    for goal, code, result in (("main", 0, "true"), ("fail", 1, "false"), ("halt(3)", 3, "halt"),
                               ("X is foo + 1", 2, "error")):
        assert main(["run", str(prog), "-g", goal, "--json"]) == code
        data = json.loads(capsys.readouterr().out)
        assert (data["exit_code"], data["result"], data["goal"]) == (code, result, goal)
        assert data["output"] == ("hello\n" if goal == "main" else "")
        assert bool(data["messages"]) == (goal in ("fail", "X is foo + 1"))


def test_pddl_json_names_the_files(tmp_path, capsys):
    assert main(["pddl", str(tmp_path), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["problem_name"] == "cranfield" and not data["strips"]
    assert (tmp_path / "domain.pddl").read_text().startswith("(define (domain")
    assert data["domain"] == str(tmp_path / "domain.pddl") and data["problem"] == str(tmp_path / "problem.pddl")
