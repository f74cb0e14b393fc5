"""The memory budget on every command that searches (issue 27, item 5):
`--memory SIZE` on plan, recover, supervise, campaign and diagnose, parsed
and defaulted as for run/query (repl/options.py); a search that reaches it
stops with exit 2 and resource_error(memory), saying how to raise it.
`recall plan --strategy bfs` once ran 11 minutes and reached 16 GB."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import recall.lang.memory as memory
from recall.repl.cli import main

SITUATIONS = Path(__file__).resolve().parents[2] / "kb" / "situations"
COMMANDS = {
    "plan": ["plan"],
    "recover": ["recover", str(SITUATIONS / "shaft_lever.kb")],
    "supervise": ["supervise"],
    "campaign": ["campaign", "--products", "1"],
    "diagnose train": ["diagnose", "train", "--out", "model.kb", "--examples", "10", "--nominal", "1"],
    "diagnose eval": ["diagnose", "eval", "--examples", "1"],
}


def recall(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.run([sys.executable, "-m", "recall", *args], capture_output=True, text=True, env=env,
                          timeout=900, cwd=cwd)


@pytest.fixture
def budget_restored():
    """A command run in this process sets its budget and caps the data
    segment: both put back afterwards, for the tests that follow."""
    import resource
    old, soft = memory.memory_limit(), resource.getrlimit(resource.RLIMIT_DATA)
    yield
    memory.set_memory_limit(old)
    resource.setrlimit(resource.RLIMIT_DATA, soft)


def said_out_of_memory(err: str, size: str) -> bool:
    return (f"resource_error(memory): the memory budget of {size} was reached" in err
            and "raise it with --memory SIZE" in err and "Traceback" not in err)


def test_plan_bfs_stops_at_the_budget_with_exit_2():
    r = recall("plan", "--strategy", "bfs", "--memory", "150M")
    assert r.returncode == 2, r.stderr
    assert said_out_of_memory(r.stderr, "150 MiB"), r.stderr
    assert "--memory 300M" in r.stderr and r.stdout == ""


def test_recover_search_stops_at_the_budget_with_exit_2(tmp_path):
    # the complete search, uniform cost: thousands of nodes, polled every 1024
    r = recall(*COMMANDS["recover"], "--unguided", "--heuristic", "blind", "--memory", "1M",
               "--store", str(tmp_path / "s.sqlite"))
    assert r.returncode == 2, r.stderr
    assert said_out_of_memory(r.stderr, "1 MiB"), r.stderr


SEARCHING = {**{k: v for k, v in COMMANDS.items() if k != "diagnose eval"}, "plan": ["plan", "--strategy", "bfs"],
             "recover": [*COMMANDS["recover"], "--unguided", "--heuristic", "blind"],
             "supervise": ["supervise", "--fault", "defective:sp1@cb1", "--operator", "planner"]}


@pytest.mark.parametrize("name", sorted(SEARCHING))
def test_each_command_applies_its_budget(tmp_path, monkeypatch, capsys, budget_restored, name):
    """The process over any budget (its RSS read as 1 TiB): each command
    stops at its first check, exit 2 and the message, nothing written."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(memory, "rss", lambda: 1 << 40)
    store = ["--store", str(tmp_path / "s.sqlite")] if name in ("recover", "supervise", "campaign") else []
    assert main([*SEARCHING[name], "--memory", "1G", *store]) == 2
    assert said_out_of_memory(capsys.readouterr().err, "1 GiB")
    assert not (tmp_path / "model.kb").exists()


def test_diagnose_eval_sets_its_budget(capsys, budget_restored):
    """An evaluation searches nothing: the budget is set, and it ends well within it."""
    assert main([*COMMANDS["diagnose eval"], "--memory", "1G", "--json"]) == 0
    assert memory.memory_limit() == 1 << 30


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_a_bad_size_is_exit_2(tmp_path, capsys, name, budget_restored):
    assert main([*COMMANDS[name], "--memory", "12Q", "--store", str(tmp_path / "s.sqlite")]
                if name in ("recover", "supervise", "campaign") else [*COMMANDS[name], "--memory", "12Q"]) == 2
    err = capsys.readouterr().err
    assert "--memory: not a memory size: '12Q'" in err
    assert not (tmp_path / "s.sqlite").exists()


def test_the_default_is_run_and_querys(budget_restored):
    from recall.repl.cli import build_parser
    for name, argv in COMMANDS.items():
        args = build_parser(argv[0]).parse_args(argv)
        assert args.memory is None, name         # apply_budget(None): memory.default_limit()


def test_a_campaign_stopped_by_the_budget_reports_the_products_done(tmp_path, monkeypatch, capsys,
                                                                    budget_restored):
    from recall.kb.supervision import campaign
    real = campaign.Supervisor.run
    calls = []

    def run(self, ops):
        calls.append(1)
        if len(calls) == 2:
            raise MemoryError("memory budget exceeded")
        return real(self, ops)
    monkeypatch.setattr(campaign.Supervisor, "run", run)
    code = main(["campaign", "--products", "3", "--memory", "4G", "--json", "--store", str(tmp_path / "s.sqlite")])
    out = capsys.readouterr()
    assert code == 2
    data = json.loads(out.out)
    assert data["products"] == 1 and data["interrupted"] is True
    assert said_out_of_memory(out.err, "4 GiB") and "stopped after 1 of 3 products" in out.err


@pytest.mark.parametrize("search", ["best_first", "depth_first"])
def test_the_searches_poll_the_budget(monkeypatch, search):
    """Both searches of kb.planning.search (the planner's, the recovery's
    fallback) read the memory every POLL_EXPANSIONS nodes."""
    from recall.kb import load_engine
    from recall.kb.planning import domain_for, problem_of
    from recall.kb.planning import search as searches
    engine = load_engine([])
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    task = domain.task(init, goal)
    run = getattr(searches, search)
    never, blind = (lambda bits: False), (lambda bits: 0)
    n = 3 * memory.POLL_EXPANSIONS
    assert run(task, task.bits(init), never, blind, max_expansions=n).expanded > n   # room enough
    monkeypatch.setattr(memory, "rss", lambda: 1 << 40)
    old = memory.memory_limit()
    memory.set_memory_limit(1 << 30)
    try:
        with pytest.raises(MemoryError):
            run(task, task.bits(init), never, blind, max_expansions=n)
    finally:
        memory.set_memory_limit(old)
