"""Faults the fuzz suite found, each pinned as one run naming where it was:
regression tests, so each must stay fixed."""
from __future__ import annotations

import pytest

from .forkrun import run_cli

CASES = [
    ("repl/cmd_sim.py: a plan file that is not UTF-8 is a UnicodeDecodeError",
     ["sim", "--plan", "{latin1.pl}"], b""),
    ("sim/: obstacle size=nan aborts the process inside Chipmunk (SIGABRT)",
     ["sim", "--plan", "{plan.json}", "--json", "--fault", "obstacle:0.3,0.1,size=nan"], b""),
    ("lang/writer.py: a big integer cannot be written (Python's digit limit)",
     ["repl", "--no-kb"], b"X is 10^5000, write(X).\n"),
    ("lang/builtins.py: char_code(_, -1) lets a ValueError out",
     ["repl", "--no-kb"], b"char_code(_, -1).\n"),
    ("lang/arith.py: cot(0) lets a ZeroDivisionError out",
     ["repl", "--no-kb"], b"X is cot(0).\n"),
    ("lang/reader.py: a term nested 3000 deep is a RecursionError",
     ["repl", "--no-kb"], b"X = " + b"f(" * 3000 + b"a" + b")" * 3000 + b".\n"),
    ("lang (length/2): length(L, L) runs past the inference limit and hangs",
     ["repl", "--no-kb", "--limit", "100000"], b"length(L, L).\n"),
]


@pytest.mark.parametrize("why, argv, stdin", CASES, ids=[c[0].split(":")[0] + "-" + str(i)
                                                         for i, c in enumerate(CASES)])
def test_found_fault_stays_fixed(why, argv, stdin, files, sandbox):
    args = [str(files[w[1:-1]]) if w.startswith("{") else w for w in argv]
    outcome = run_cli(args, stdin=stdin, timeout=8, env=sandbox["env"], cwd=sandbox["cwd"])
    assert not outcome.problems(), f"{why} -- {', '.join(outcome.problems())}"
