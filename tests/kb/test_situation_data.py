"""A situation file is data (issue 28): parsed, never run. A directive, a
rule or a fact of another predicate is refused with file:line and exit 2,
before anything of the file is called."""
import subprocess
import sys
from pathlib import Path

import pytest

from recall.kb.load import SituationFileError, load_situation, read_situation_file
from recall.lang import Engine

ROOT = Path(__file__).parents[2]
SITUATIONS = ROOT / "kb" / "situations"
TRAINING = SITUATIONS / "fig4_defective_sp1.kb"


def recall(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _with(tmp_path, name, extra):
    p = tmp_path / f"{name}.kb"
    p.write_text(TRAINING.read_text() + extra)
    return p


CASES = {
    "halt": (":- halt(3).\n", "directive"),
    "loop": (":- repeat, fail.\n", "directive"),
    "query": ("?- halt(3).\n", "directive"),
    "init": (":- initialization(halt(3)).\n", "directive"),
    "rule": ("foo :- bar.\n", "rule"),
    "situation_rule": ("failure_observation(fig4, D, A) :- halt(3).\n", "rule"),
    "other": ("declare_fluent(levitating/1).\n", "only facts of"),
}


@pytest.mark.parametrize("name", sorted(CASES))
@pytest.mark.parametrize("cmd", ["learn", "recover", "pddl"])
def test_code_in_a_situation_is_refused_never_run(tmp_path, cmd, name):
    extra, what = CASES[name]
    path = _with(tmp_path, name, "\n" + extra)
    line = TRAINING.read_text().count("\n") + 2
    args = {"learn": ["learn", str(path), "--store", str(tmp_path / "e.sqlite")],
            "recover": ["recover", str(path), "--store", str(tmp_path / "e.sqlite")],
            "pddl": ["pddl", str(tmp_path / "out"), "--situation", str(path)]}[cmd]
    r = recall(*args, timeout=60)          # a looping directive must not hang
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert f"{path}:{line}:" in r.stderr and what in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "out").exists() and not (tmp_path / "e.sqlite").exists()


def test_a_directive_that_writes_a_file_does_not_run(tmp_path):
    target = tmp_path / "planted.txt"
    path = _with(tmp_path, "writer", f"\n:- open('{target}', write, S), write(S, x), close(S).\n")
    for cmd in (["learn", str(path), "--store", str(tmp_path / "e.sqlite")],
                ["recover", str(path), "--store", str(tmp_path / "e.sqlite")],
                ["pddl", str(tmp_path / "out"), "--situation", str(path)]):
        r = recall(*cmd)
        assert r.returncode == 2 and "directive" in r.stderr
        assert not target.exists()


def test_the_top_level_recover_reads_data_only(tmp_path):
    target = tmp_path / "planted.txt"
    path = tmp_path / "s.kb"
    path.write_text(f":- open('{target}', write, S), close(S).\n")
    r = subprocess.run([sys.executable, "-m", "recall.repl.cli"], input=f"recover('{path}').\n",
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert "directive" in r.stdout + r.stderr and not target.exists()


def test_reader_refuses_with_line_and_loads_facts():
    with pytest.raises(SituationFileError, match=r":1: a directive"):
        read_situation_file_text(":- halt(3).\n")
    for path in sorted(SITUATIONS.glob("*.kb")):
        e = Engine()
        used = load_situation(e, str(path))
        assert used == str(path) and set(e.loaded_files[used]) >= {("failure_situation", 4),
                                                                    ("plan_before_failure", 3)}


def read_situation_file_text(text):
    import tempfile
    with tempfile.NamedTemporaryFile("w", suffix=".kb", delete=False) as f:
        f.write(text)
    try:
        return read_situation_file(f.name)
    finally:
        Path(f.name).unlink()


def test_shipped_situations_read_as_facts_equal_consulted():
    """The shipped situations give the same facts read as data as consulted."""
    from recall.kb.operators import facts_of
    from recall.lang.writer import writeq
    for path in sorted(SITUATIONS.glob("*.kb")):
        data, code = Engine(), Engine()
        load_situation(data, str(path))
        code.consult_file(str(path))
        assert data.loaded_files[str(path)] == code.loaded_files[str(path)]
        for name, arity in data.loaded_files[str(path)]:
            got = [[writeq(a) for a in f] for f in facts_of(data, name, *[None] * arity)]
            want = [[writeq(a) for a in f] for f in facts_of(code, name, *[None] * arity)]
            assert got == want and got
