"""Our own ISO conformance cases, per builtin family, run by one Prolog
driver under recall and under swipl (tests/lang/conformance/). A case that
SWI-Prolog deliberately answers differently carries a key naming the
paragraph of docs/conformance.md that says so, and is skipped under swipl.

Skipped on the swipl side when swipl is absent."""
from __future__ import annotations

import io
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from recall.lang import Engine
from recall.lang.terms import Atom
from recall.lang.writer import writeq

HERE = Path(__file__).parent / "conformance"
DRIVER = HERE / "driver.pl"
FAMILIES = sorted(p for p in HERE.glob("*.pl") if p != DRIVER)
DOC = Path(__file__).resolve().parents[2] / "docs" / "conformance.md"
SWIPL = shutil.which("swipl")
SUMMARY = re.compile(r"(\d+) passed, (\d+) failed$", re.M)


def _recall(family: Path, tmp: Path) -> str:
    e = Engine()
    out = io.StringIO()
    e.out = out
    e.warn = lambda msg: None
    e.consult_file(str(DRIVER))
    e.consult_file(str(family))
    e.inference_limit = 50_000_000
    assert e.once_text(f"asserta(tmp_dir({writeq(Atom(str(tmp)))})), run(recall)") is not None
    return out.getvalue()


def _swipl(family: Path, tmp: Path) -> str:
    goal = f"asserta(tmp_dir({writeq(Atom(str(tmp)))})), run(swi)"
    proc = subprocess.run([SWIPL, "-q", "-g", goal, "-t", "halt", str(DRIVER), str(family)],
                          capture_output=True, text=True, timeout=300)
    return proc.stdout


def _failures(output: str) -> tuple[int, list[str]]:
    m = SUMMARY.search(output)
    assert m, f"no summary line in:\n{output}"
    return int(m.group(1)), [line for line in output.splitlines() if line.startswith("FAIL")]


@pytest.mark.parametrize("family", FAMILIES, ids=lambda p: p.stem)
def test_recall_meets_every_case(family, tmp_path):
    passed, failures = _failures(_recall(family, tmp_path))
    assert failures == []
    assert passed >= 20


@pytest.mark.skipif(SWIPL is None, reason="swipl not installed (apt-get install swi-prolog-nox)")
@pytest.mark.parametrize("family", FAMILIES, ids=lambda p: p.stem)
def test_swipl_meets_the_shared_cases(family, tmp_path):
    """The expectations are ISO's; SWI-Prolog meeting them checks the cases themselves."""
    _, failures = _failures(_swipl(family, tmp_path))
    assert failures == []


def test_every_deliberate_difference_is_documented():
    e = Engine()
    e.consult_file(str(DRIVER))
    keys: set[str] = set()
    for family in FAMILIES:
        e.consult_file(str(family))
        keys |= {sol["K"].name for sol in e.solve_text("t(_, _, K)")}
    doc = DOC.read_text(encoding="utf-8")
    missing = sorted(k for k in keys if f"`{k}`" not in doc)
    assert keys and missing == []
