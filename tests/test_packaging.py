"""The distribution claims one import name, `recall`, and carries the data
its commands read (grammar, library, kb files, situations)."""
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    # Built from a copy: a stale build/ folder in the source tree would hide a package the configuration misses.
    source = tmp_path_factory.mktemp("source") / "recall"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__", ".git"))
    out = tmp_path_factory.mktemp("wheel")
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
                        "-w", str(out), str(source)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {r.stderr.strip()[-300:]}")
    (path,) = out.glob("recall-*.whl")
    return zipfile.ZipFile(path)


def test_one_top_level_import_name(wheel):
    tops = {n.split("/")[0] for n in wheel.namelist() if not n.split("/")[0].endswith(".dist-info")}
    assert tops == {"recall"}
    top_level = next(n for n in wheel.namelist() if n.endswith(".dist-info/top_level.txt"))
    assert wheel.read(top_level).decode().split() == ["recall"]


def test_the_data_the_commands_read_is_inside(wheel):
    names = set(wheel.namelist())
    for must in ["recall/lang/grammar.lark", "recall/lang/library.pl", "recall/kb/operators.kb",
                 "recall/kb/situations/fig4_defective_sp1.kb", "recall/__main__.py"]:
        assert must in names, must
    shipped_kb = {Path(n).name for n in names if n.startswith("recall/kb/") and n.endswith(".kb")}
    in_tree = {p.name for p in (ROOT / "kb").rglob("*.kb")}
    assert in_tree <= shipped_kb


def test_every_module_of_the_source_tree_is_inside(wheel):
    names = set(wheel.namelist())
    for folder in ["lang", "kb", "sim", "repl", "recall"]:
        for module in (ROOT / folder).rglob("*.py"):
            inside = "recall/" + str(module.relative_to(ROOT)) if folder != "recall" \
                else str(module.relative_to(ROOT))
            assert inside in names, f"{module.relative_to(ROOT)} is not in the wheel"


def test_python_dash_m_recall(tmp_path):
    r = subprocess.run([sys.executable, "-m", "recall", "--version"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("recall "), r.stderr
