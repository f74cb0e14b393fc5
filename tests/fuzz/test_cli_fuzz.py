"""Random command lines and random piped queries: never a traceback, a hang,
a crash signal or an exit code outside repl/exitcodes.py."""
from __future__ import annotations

from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from recall.lang import Engine

from .forkrun import run_cli
from .inputs import argv, query_text
from .known import known_cause

# No shrinking: every example is a process run of up to a second or two, and
# a failing command line is readable as it was drawn.
FUZZ = settings(deadline=None, suppress_health_check=list(HealthCheck), derandomize=False,
                phases=[Phase.explicit, Phase.reuse, Phase.generate])
BUILTINS = sorted({(n, a) for n, a in list(Engine().table) if not n.startswith("$")})


@settings(FUZZ, max_examples=120)
@given(data=st.data())
def test_random_command_lines(data, files, sandbox):
    args = data.draw(argv(files))
    outcome = run_cli(args, timeout=60, env=sandbox["env"], cwd=sandbox["cwd"])
    halts = any("halt(" in str(a) for a in args)
    assume(not (outcome.problems(halts) and known_cause(outcome)))       # pinned in test_known_failures
    assert not outcome.problems(halts), outcome.describe()


@settings(FUZZ, max_examples=200)
@given(text=query_text(BUILTINS))
def test_random_piped_queries(text, sandbox):
    outcome = run_cli(["repl", "--no-kb", "--limit", "200000"], stdin=text, timeout=30, env=sandbox["env"],
                      cwd=sandbox["cwd"])
    halts = b"halt(" in text
    assume(not (outcome.problems(halts) and known_cause(outcome)))       # pinned in test_known_failures
    assert not outcome.problems(halts), outcome.describe() + f"\n--- input: {text!r}"
