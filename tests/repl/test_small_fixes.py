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
