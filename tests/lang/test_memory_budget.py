"""The memory budget: runaway programs stop with resource_error(memory) well
before 2 GB of resident memory, catchably; big integers print at any size.

Each runaway runs as `recall run` in a subprocess whose peak RSS is measured
(getrusage of the child), with the default budget or a smaller --memory.
"""
import json
import subprocess
import sys

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.lang import Engine, PrologError
from recall.lang.integers import decimal_int, format_int
from recall.lang.memory import apply_budget, default_limit, memory_limit, parse_size, set_memory_limit

GB = 10 ** 9
MEASURE = """
import json, resource, subprocess, sys
p = subprocess.run(sys.argv[1:], capture_output=True, text=True)
print(json.dumps({"rc": p.returncode, "out": p.stdout, "err": p.stderr,
                  "rss": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024}))
"""


def recall_run(*args: str) -> dict:
    """`recall run ARGS` in a child process: exit code, output and peak RSS in bytes."""
    cmd = [sys.executable, "-c", MEASURE, sys.executable, "-m", "recall.repl.cli", "run", *args]
    return json.loads(subprocess.run(cmd, capture_output=True, text=True, timeout=600).stdout)


@pytest.fixture
def program(tmp_path):
    path = tmp_path / "runaway.pl"
    path.write_text("nt :- nt, x.\n"
                    "dbl(0, A, A) :- !.\n"
                    "dbl(N, A, B) :- atom_concat(A, A, C), N1 is N-1, dbl(N1, C, B).\n")
    return str(path)


def test_runaway_recursion_stops_before_2gb_with_the_default_budget(program):
    r = recall_run(program, "-g", "nt")
    assert r["rc"] == 2
    assert "Not enough resources: memory" in r["err"] and "--memory" in r["err"]
    assert "Traceback" not in r["err"]
    assert r["rss"] < 2 * GB


@pytest.mark.parametrize("goal", ["length(L, 100000000)", "numlist(1, 100000000, L)",
                                  "dbl(40, ab, X)", "X is 2^(2^40)", "X is 1 << (1 << 40)",
                                  "findall(f(X, Y, Z), between(1, 100000000, X), L)"])
def test_runaways_stop_with_resource_error(program, goal):
    r = recall_run(program, "--memory", "400M", "-g", goal)
    assert r["rc"] == 2, r
    assert "Not enough resources: memory" in r["err"] and "Traceback" not in r["err"]
    assert r["rss"] < 800 * 10 ** 6


def test_resource_error_is_catchable_and_the_program_goes_on(program):
    goal = ("catch(nt, error(resource_error(memory), _), (write(caught), nl)), "
            "length(L, 1000), write(after), nl")
    r = recall_run(program, "--memory", "300M", "-g", goal)
    assert (r["rc"], r["out"]) == (0, "caught\nafter\n")
    assert r["rss"] < 600 * 10 ** 6


def test_stack_limit_flag_sets_the_budget(program):
    goal = ("set_prolog_flag(stack_limit, 250000000), current_prolog_flag(stack_limit, L), "
            "write(L), nl, catch(nt, error(E, _), (print(E), nl))")
    r = recall_run(program, "--memory", "0", "-g", goal)
    assert (r["rc"], r["out"]) == (0, "250000000\nresource_error(memory)\n")
    assert r["rss"] < 600 * 10 ** 6


def test_a_huge_fact_file_stops_at_the_budget(tmp_path):
    path = tmp_path / "facts.pl"
    with open(path, "w") as f:
        for i in range(120_000):
            f.write(f"fact(k{i}, {i}, \"s{i}\", [a, b, c]).\n")
    r = recall_run(str(path), "--memory", "100M", "-g", "true")
    assert r["rc"] == 2 and "Not enough resources: memory" in r["err"], r
    assert r["rss"] < 400 * 10 ** 6


def test_bad_memory_size_is_a_usage_error(program):
    r = recall_run(program, "--memory", "lots", "-g", "true")
    assert r["rc"] == 2 and "--memory" in r["err"] and "Traceback" not in r["err"]


def test_run_has_a_default_inference_limit_that_a_flag_lifts(tmp_path):
    from recall.repl import cli
    from recall.repl.cmd_run import RUN_INFERENCE_LIMIT
    args = cli.build_parser().parse_args(["run", "x.pl"])
    assert args.limit == RUN_INFERENCE_LIMIT > 0
    prog = tmp_path / "count.pl"
    prog.write_text("count(N, N) :- !.\ncount(I, N) :- I1 is I+1, count(I1, N).\n")
    limited = recall_run(str(prog), "--limit", "1000", "-g", "count(0, 10000)")
    assert limited["rc"] == 2 and "inference limit" in limited["err"]
    assert recall_run(str(prog), "--limit", "0", "-g", "count(0, 10000)")["rc"] == 0


def test_memory_error_from_python_becomes_resource_error_in_the_program():
    e = Engine()

    @e.det("take_all_memory", 0)
    def _(e, a):
        raise MemoryError()
    assert e.once_text("catch(take_all_memory, error(resource_error(memory), _), true)") == {}
    with pytest.raises(PrologError) as info:
        e.once_text("take_all_memory")
    assert "memory" in str(info.value)


def test_budget_checks_in_process():
    old = memory_limit()
    try:
        set_memory_limit(10 ** 6)          # below what this process already holds
        e = Engine()
        sol = e.once_text("catch(length(L, 20000000), error(resource_error(R), _), true)")
        assert sol["R"].name == "memory"
    finally:
        set_memory_limit(old)


def test_parse_size_and_defaults():
    assert parse_size("512M") == 512 << 20 and parse_size("2G") == 2 << 30
    assert parse_size("1.5GiB") == 3 << 29 and parse_size("1000") == 1000
    with pytest.raises(ValueError):
        parse_size("lots")
    assert 0 < default_limit() <= 3 << 29
    old = memory_limit()
    try:
        assert apply_budget("0") == 0 and memory_limit() == 0
    finally:
        set_memory_limit(old)


@pytest.mark.parametrize("exponent", [5000, 100_000])
def test_big_integers_print_at_any_size(exponent):
    e = Engine()
    e.out = __import__("io").StringIO()
    assert e.once_text(f"X is 10^{exponent}, write(X), atom_length(X, N)")["N"] == exponent + 1
    assert e.out.getvalue() == "1" + "0" * exponent


def test_huge_integer_text_is_exact():
    for value in (10 ** 30000 + 12345, -(7 ** 50000), 2 ** 200000 - 1):
        assert format_int(value) == str(value)
        assert int(format_int(value)) == value


def test_a_thirty_million_digit_integer_is_printed_not_hung_on():
    # 2^(10^8): CPython 3.11's own conversion is quadratic (hours); the digits
    # are checked by their count, the first (Decimal power) and the last (pow mod 10^5) ones.
    e = Engine()
    answer = e.once_text("X is 2**100000000, format(atom(A), '~d', [X]), atom_length(A, N), "
                         "sub_atom(A, 0, 5, _, First), sub_atom(A, _, 5, 0, Last)")
    assert answer["N"] == 30103000
    assert answer["First"].name == "36846" and answer["Last"].name == "09376"


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=0, max_value=10 ** 12_000) | st.integers(min_value=-(2 ** 250_000), max_value=0))
def test_integer_text_both_ways_agrees_with_python(value):
    assert format_int(value) == str(value)
    assert decimal_int(str(abs(value))) == abs(value)


def test_a_power_too_big_to_compute_soon_is_a_resource_error_and_powers_of_two_are_not():
    e = Engine()
    for goal in ("X is 7^(10^8)", "X is 7**(10^8)", "X is (-3)^(10^9)"):
        answer = e.once_text(f"catch({goal}, error(resource_error(R), _), true)")
        assert answer is not None and answer["R"].name == "integer_size", goal
    assert e.once_text("X is 2^(10^8), Y is X mod 1000")["Y"] == pow(2, 10 ** 8, 1000)
    assert e.once_text("X is 7^(10^5), Y is X mod 1000")["Y"] == pow(7, 10 ** 5, 1000)


def test_a_three_million_digit_literal_is_read():
    e = Engine()
    n, m = 3_000_000, 1_000_003
    answer = e.once_text("X = " + "7" * n + f", Y is X mod {m}")
    # 77...7 (n sevens) = 7 (10^n - 1) / 9
    assert answer["Y"] == 7 * (pow(10, n, 9 * m) - 1) // 9 % m


def test_solutions_of_builtins_count_toward_the_inference_limit():
    from recall.lang import InferenceLimitExceeded
    e = Engine()
    e.inference_limit = 50_000
    with pytest.raises(InferenceLimitExceeded):
        e.once_text("between(1, inf, _), fail")
    assert e.once_text("between(1, 3, X), X > 2") == {"X": 3}
