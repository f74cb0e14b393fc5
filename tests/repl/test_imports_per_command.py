"""What a command imports is what it runs: `recall plan` and `recall recover`
load no prompt-toolkit, matplotlib, scikit-learn or pymunk (each costs tens
to hundreds of milliseconds of start-up a user waits for)."""
import re
import subprocess
import sys
from pathlib import Path

import pytest

SITUATION = Path(__file__).parents[2] / "kb" / "situations" / "shaft_lever.kb"
HEAVY = ("prompt_toolkit", "matplotlib", "sklearn", "pymunk")


def imported(tmp_path, *args: str) -> set[str]:
    r = subprocess.run([sys.executable, "-X", "importtime", "-m", "recall", *args], capture_output=True,
                       text=True, cwd=tmp_path, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    return {m.group(1).split(".")[0] for m in re.finditer(r"^import time:\s+\d+ \|\s+\d+ \| *(\S+)$", r.stderr,
                                                        re.M)}


@pytest.mark.parametrize("args", [("plan", "--json"),
                                  ("recover", str(SITUATION), "--json", "--store", "episodes.sqlite")])
def test_plan_and_recover_load_none_of_the_heavy_packages(tmp_path, args):
    loaded = imported(tmp_path, *args)
    assert "recall" in loaded                       # the probe itself works
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_the_probe_sees_a_heavy_import(tmp_path):
    """The same probe on a command that needs the simulator finds pymunk."""
    assert "pymunk" in imported(tmp_path, "sim", "--json")


# What `recall query true` needs none of: each was imported at every start
# and cost a few milliseconds of the 0.08 s the issue allows (issue 22).
# hashlib and hmac load OpenSSL (3.6 ms): the caches' digests are BLAKE2b's own module (lang.digest).
LIGHT = ("dataclasses", "inspect", "logging", "traceback", "json", "decimal", "random", "shutil", "threading",
         "hashlib", "hmac")


def test_a_query_loads_none_of_the_modules_it_does_not_run(tmp_path):
    imported(tmp_path, "query", "true")              # the snapshot kept, then restored
    loaded = imported(tmp_path, "query", "true")
    assert "recall" in loaded
    assert not loaded & set(LIGHT), sorted(loaded & set(LIGHT))


def test_logging_is_configured_when_first_imported():
    code = ("import argparse, sys\nfrom recall.repl import cli\n"
            "cli._configure_logging(argparse.Namespace(quiet=False, verbose=1))\n"
            "assert 'logging' not in sys.modules\n"
            "import logging\nlogging.getLogger('recall.x').info('hello')\n"
            "assert not any(isinstance(f, cli._ConfigureLogging) for f in sys.meta_path)\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "recall: INFO: hello\n", r.stderr


def test_the_process_ends_with_the_collector_frozen_and_a_call_does_not():
    """The last collection of an ending process only traces what the exit
    frees: `recall` freezes it; main(argv) in a long-lived process does not."""
    code = ("import atexit, gc, sys\nfrom recall.repl.cli import main\n"
            "assert main(['query', '--no-kb', 'true']) == 0 and gc.get_freeze_count() == 0\n"
            "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0, file=sys.stderr))\n"
            "sys.argv = ['recall', 'query', '--no-kb', 'true']\nsys.exit(main())\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "frozen True\n", r.stderr


def test_the_sized_help_is_argparses_own(monkeypatch):
    """The formatter that finds the width without shutil formats as
    argparse's does with the width shutil gives."""
    import argparse

    from recall.repl import cli
    for columns in ("50", "132"):
        monkeypatch.setenv("COLUMNS", columns)
        texts = []
        for formatter in (argparse.RawDescriptionHelpFormatter, cli.sized(argparse.RawDescriptionHelpFormatter)):
            p = argparse.ArgumentParser(prog="x", description="a " * 80, formatter_class=formatter)
            p.add_argument("--flag", metavar="N", help="the help of a flag " * 6)
            texts.append(p.format_help())
        assert texts[0] == texts[1]
