"""Each long command shows its progress on a terminal, and nothing of it
reaches a pipe, a --json output or a -q run."""
from __future__ import annotations

import io
import json
import sys

import pytest
from rich.console import Console

from recall.kb import KB_DIR
from recall.repl import progress
from recall.repl.cli import main


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def _commands(tmp):
    """(argv without --json, what the progress shows on a terminal)."""
    return {
        "plan": (["plan"], ["planning cranfield: ", " expanded, ", "best f ", "nodes/s"]),
        "sim": (["sim"], ["simulating cranfield", "/53", "(scara,"]),
        "recover": (["recover", str(KB_DIR / "situations" / "shaft_lever.kb"), "--unguided",
                     "--store", str(tmp / "none.sqlite")], ["recovering: fallback: ", " nodes, ", "nodes/s"]),
        "supervise": (["supervise", "--store", str(tmp / "s.sqlite")], ["/53"]),
        "campaign": (["campaign", "--products", "2", "--faults", "slip", "--store", str(tmp / "c.sqlite")],
                     ["campaign", "/2"]),
        "diagnose train": (["diagnose", "train", "--examples", "10", "--nominal", "1",
                            "--out", str(tmp / "m.kb"), "--envelope", str(tmp / "e.kb")],
                           ["nominal runs: ", "training campaign: ", "/10"]),
        "diagnose eval": (["diagnose", "eval", "--examples", "3"], ["held-out campaign: ", "/3"]),
        "demo": (["demo", "--store", str(tmp / "d.sqlite")], ["/53", "/24", "/16"]),
    }


NAMES = ["plan", "sim", "recover", "supervise", "campaign", "diagnose train", "diagnose eval"]


def on_a_terminal(monkeypatch) -> io.StringIO:
    """stderr is a terminal from now on; what rich draws there is kept in the
    returned buffer. Called in the test itself: pytest sets its own stderr
    for each phase of a test."""
    buf = io.StringIO()
    console = Console(file=buf, force_terminal=True, width=200, no_color=True)
    monkeypatch.setattr(sys, "stderr", Tty())
    monkeypatch.delenv("TERM", raising=False)
    monkeypatch.setattr(progress, "stderr_console", lambda given=None: given if given is not None else console)
    return buf


@pytest.mark.parametrize("name", [*NAMES, "demo"])     # demo's pipe and --json: test_supervise_cli
def test_the_progress_is_drawn_on_a_terminal(name, tmp_path, monkeypatch):
    argv, shown = _commands(tmp_path)[name]
    terminal = on_a_terminal(monkeypatch)
    assert main(argv) in (0, 1), name
    drawn = terminal.getvalue()
    for text in shown:
        assert text in drawn, (name, text, drawn[-400:])


@pytest.mark.parametrize("name", NAMES)
def test_json_on_a_terminal_is_the_result_alone(name, tmp_path, capsys, monkeypatch):
    argv, _ = _commands(tmp_path)[name]
    terminal = on_a_terminal(monkeypatch)
    assert main([*argv, "--json"]) in (0, 1), name
    out = capsys.readouterr().out
    json.loads(out)
    assert terminal.getvalue() == "" and sys.stderr.getvalue() == ""


@pytest.mark.parametrize("name", NAMES)
def test_nothing_of_the_progress_reaches_a_pipe(name, tmp_path, capsys, monkeypatch):
    drawn = []
    monkeypatch.setattr(progress, "stderr_console", lambda given: drawn.append(given))
    argv, shown = _commands(tmp_path)[name]
    assert main(argv) in (0, 1), name
    captured = capsys.readouterr()
    assert not drawn, name
    for text in shown:
        if text.strip() and not text.startswith("/"):
            assert text not in captured.err, (name, text)
    assert "\r" not in captured.out + captured.err and "\x1b[" not in captured.err


@pytest.mark.parametrize("name", ["plan", "sim"])
def test_quiet_on_a_terminal_shows_no_progress(name, tmp_path, monkeypatch):
    argv, _ = _commands(tmp_path)[name]
    terminal = on_a_terminal(monkeypatch)
    assert main(["-q", *argv]) in (0, 1)
    assert terminal.getvalue() == ""
