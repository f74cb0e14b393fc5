"""The smaller items of issue 27, each checked."""
from __future__ import annotations

import re
from pathlib import Path

from recall.repl import cli

ROOT = Path(__file__).resolve().parents[2]


def test_the_query_inference_limit_names_inferences(capsys):
    """`recall query`'s --limit is the solution count: the limit's message
    names --inferences, the option that raises it."""
    code = cli.main(["query", "--no-kb", "--inferences", "1000", "between(1, inf, X), X > 10**9"])
    err = capsys.readouterr().err
    assert code == 2
    assert "inference limit of 1,000 exceeded; raise it with --inferences N" in err
    assert "--limit" not in err


def test_recall_help_names_every_environment_variable_recall_reads():
    read = set()
    for package in ("lang", "repl", "kb", "sim"):
        for path in (ROOT / package).rglob("*.py"):
            read |= set(re.findall(r"environ(?:\.get)?\(?\[?\"(RECALL_[A-Z_]+)\"", path.read_text(encoding="utf-8")))
    assert {"RECALL_CACHE_DIR", "RECALL_NO_CACHE", "RECALL_STORE"} <= read
    text = " ".join(cli.build_parser().format_help().split())
    missing = [name for name in sorted(read) if name not in text]
    assert missing == []


def test_the_diagnosis_model_is_in_the_top_level_as_the_readme_says():
    """README: `listing(diagnosis_rule)`, `show_frame(dnode_0)` in the top
    level -- with no consult first (the shipped model, read as data)."""
    import subprocess
    import sys
    readme = " ".join((ROOT / "README.md").read_text(encoding="utf-8").split())
    assert "`listing(diagnosis_rule)`, `show_frame(dnode_0)` in the top level" in readme
    r = subprocess.run([sys.executable, "-m", "recall"], input="show_frame(dnode_0).\nlisting(diagnosis_rule).\n",
                       capture_output=True, text=True, timeout=300)
    assert "Frame: dnode_0 {" in r.stdout and "isa: diagnosis_node" in r.stdout
    assert "diagnosis_rule(defective_assembly, [" in r.stdout
    assert "ERROR" not in r.stdout + r.stderr


def test_recall_query_sees_the_diagnosis_model(capsys):
    assert cli.main(["query", "diagnosis_node(0, split(F, _, _, _))"]) == 0
    assert capsys.readouterr().out.startswith("F = ")


def _supervise(tmp_path, *args):
    import json
    import os
    import subprocess
    import sys
    r = subprocess.run([sys.executable, "-m", "recall", "supervise", "--fault", "defective:sp1@cb1", "--operator",
                        "planner", "--store", str(tmp_path / "s.sqlite"), "--json", *args], capture_output=True,
                       text=True, timeout=600, env=dict(os.environ, NO_COLOR="1"))
    return r, (json.loads(r.stdout) if r.stdout.strip() else None)


def test_supervise_diagnoses_with_the_model_it_is_given(tmp_path):
    """--model FILE: a tree whose root is a leaf (part_lost) names every
    failure part_lost; the shipped model, given by name, as by default."""
    shipped = ROOT / "kb" / "diagnosis_model.kb"
    text = shipped.read_text(encoding="utf-8")
    root = next(line for line in text.splitlines() if line.startswith("diagnosis_node(0, "))
    model = tmp_path / "leaf.kb"
    model.write_text(text.replace(root, "diagnosis_node(0, leaf(part_lost, 1.0, 1))."), encoding="utf-8")
    _, data = _supervise(tmp_path, "--model", str(model))
    assert data["failures"][0]["diagnosis"].startswith("part_lost(")
    r, data = _supervise(tmp_path, "--model", str(shipped), "--envelope", str(ROOT / "kb" / "diagnosis_envelope.kb"))
    assert r.returncode == 0, r.stderr
    assert data["failures"][0]["diagnosis"].startswith("defective_assembly(")


def test_supervise_refuses_a_bad_or_missing_model_or_envelope(tmp_path):
    bad = tmp_path / "bad.kb"
    bad.write_text(":- halt.\n")
    for option in ("--model", "--envelope"):
        r, data = _supervise(tmp_path, option, str(bad))
        assert r.returncode == 2 and data is None
        assert f"{bad}:1: a directive is not allowed" in r.stderr and "Traceback" not in r.stderr
        r, _ = _supervise(tmp_path, option, str(tmp_path / "none.kb"))
        assert r.returncode == 2 and "none.kb" in r.stderr
    assert not (tmp_path / "s.sqlite").exists()
