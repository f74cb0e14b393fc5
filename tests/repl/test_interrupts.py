"""Ctrl-C and SIGTERM stop a command with 130 / 143 wherever it is --
loading a kb's directive, a query, a supervised run, a campaign (its
partial report printed first) -- and the episode store keeps what it held
(issue 28, item 6). Each test runs the command line as a subprocess and
sends the signal once the command is seen to have started (a line on
stderr, an episode in the store): no timing is asserted."""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from recall.kb.episodes.store import EpisodeStore
from recall.lang import read_term

CODES = {signal.SIGINT: 130, signal.SIGTERM: 143}
SAYS = {signal.SIGINT: "interrupted", signal.SIGTERM: "terminated (SIGTERM)"}
SIGNALS = pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])


STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _no_command_left_running():
    """Whatever a test asserted, the commands it started do not outlive it."""
    yield
    while STARTED:
        p = STARTED.pop()
        if p.poll() is None:
            p.kill()
            p.communicate()


def start(*args: str, env: dict | None = None, cwd: Path | None = None) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-m", "recall", *args], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=cwd,
                         env=dict(os.environ, NO_COLOR="1", **(env or {})))
    STARTED.append(p)
    return p


def wait_for_line(p: subprocess.Popen, text: str, lines: list[str]) -> None:
    """Read stderr until a line holds `text` (the command has got there)."""
    while True:
        line = p.stderr.readline()
        assert line, f"ended before {text!r}: {''.join(lines)}"
        lines.append(line)
        if text in line:
            return


def finish(p: subprocess.Popen, sig: int, lines: list[str]) -> tuple[int, str, str]:
    p.send_signal(sig)
    try:
        out, err = p.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        p.kill()                        # a command the signal did not stop is not left running
        out, err = p.communicate()
        pytest.fail(f"still running 120 s after {signal.Signals(sig).name}: {err[-2000:]}")
    return p.returncode, out, "".join(lines) + err


@SIGNALS
def test_a_signal_during_a_loading_directive_stops_the_command(tmp_path, sig):
    """It was a warning, the kb went on loading and the product was run (exit 0)."""
    kb = tmp_path / "loop.kb"
    kb.write_text(":- write(user_error, looping), nl(user_error), repeat, fail.\n")
    store = tmp_path / "s.sqlite"
    p = start("supervise", "--kb", str(kb), "--store", str(store), "--operator", "none", "--json")
    lines: list[str] = []
    wait_for_line(p, "looping", lines)
    time.sleep(0.5)                     # well inside the loop
    rc, out, err = finish(p, sig, lines)
    assert rc == CODES[sig] and out == "" and f"recall supervise: {SAYS[sig]}" in err, err
    assert "Warning" not in err and not store.exists()


@SIGNALS
def test_a_signal_stops_a_query(sig):
    """It was 'ERROR: interrupted', exit 2."""
    p = start("query", "--no-kb", "--inferences", "0", "write(user_error, go), nl(user_error), repeat, fail")
    lines: list[str] = []
    wait_for_line(p, "go", lines)
    rc, out, err = finish(p, sig, lines)
    assert rc == CODES[sig] and "ERROR" not in err and f"recall query: {SAYS[sig]}" in err, err


LOCK_HOLDER = """
import sqlite3, sys, time
c = sqlite3.connect(sys.argv[1], isolation_level=None)
c.execute("BEGIN IMMEDIATE")
print("locked", flush=True)
time.sleep(600)
"""


@SIGNALS
def test_a_signal_during_a_supervised_run_leaves_the_store_as_it_was(tmp_path, sig):
    """The run's learning waits for a store another process holds; the
    signal comes during that wait: exit 130/143 (SIGTERM killed the process
    before), and the store holds its one episode, readable."""
    from recall.lang import writeq
    from recall.repl.cmd_demo import situation_runs
    prefix, fault = {n: (p, f) for n, p, f in situation_runs()}["fig4_defective_sp1"]
    plan = tmp_path / "fig4.plan"
    plan.write_text("".join(writeq(op) + "\n" for op in prefix))
    store = tmp_path / "s.sqlite"
    with EpisodeStore(store) as s:
        s.add(*read_term("e(f(a), d(b), [[g(x), []]], [])")[0].args)
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(store)], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        p = start("supervise", "--plan", str(plan), "--fault", fault, "--store", str(store), "--operator",
                  "scripted", "--json", "--seed", "1", env={"RECALL_STORE_TIMEOUT": "300"})
        lines: list[str] = []
        wait_for_line(p, "is locked by", lines)
        rc, out, err = finish(p, sig, lines)
    finally:
        holder.kill()
        holder.wait()
    assert rc == CODES[sig] and f"recall supervise: {SAYS[sig]}" in err and "Traceback" not in err, err
    with EpisodeStore(store) as s:
        assert s.count() == 1 and [writeq(e.fop) for e in s.all()] == ["f(a)"]


def _store_count(path: Path) -> int:
    try:
        c = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
        try:
            return c.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
        finally:
            c.close()
    except sqlite3.Error:
        return 0


@SIGNALS
def test_a_signal_stops_a_campaign_after_its_partial_report(tmp_path, sig):
    """It was counted as a crashed product and the campaign went on (SIGINT
    in the engine), or ended it without a report (SIGTERM, or SIGINT in the
    physics). Sent once the store holds a learned episode."""
    store = tmp_path / "c.sqlite"
    p = start("campaign", "--products", "200", "--store", str(store), "--json")
    deadline = time.monotonic() + 400
    while _store_count(store) < 1:
        assert p.poll() is None, p.communicate()
        assert time.monotonic() < deadline, "no episode learned"
        time.sleep(0.2)
    rc, out, err = finish(p, sig, [])
    assert rc == CODES[sig], err
    data = json.loads(out)
    assert data["interrupted"] is True and data["store"] == str(store) and data["crashes"] == 0
    assert data["products"] < 200 and len(data["runs"]) == data["products"]
    assert f"recall campaign: {SAYS[sig]} after {data['products']} of 200 products" in err and str(store) in err
    learned = [f["learned_episode"] for r in data["runs"] for f in r["failures"] if f["learned_episode"]]
    with EpisodeStore(store) as s:
        ids = [e.id for e in s.all()]
    assert set(learned) <= set(ids) and len(ids) >= 1
