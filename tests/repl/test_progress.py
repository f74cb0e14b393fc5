"""The progress conventions: shown only on a terminal, without --json or -q;
a throttled callback kb code can call per node; one line for a search."""
from __future__ import annotations

import argparse
import io
import sys
import time

from rich.console import Console

from recall.repl import progress


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_wanted_only_on_a_terminal_without_json_or_quiet(monkeypatch):
    monkeypatch.setattr(sys, "stderr", Tty())           # in the test: pytest swaps stderr per phase
    monkeypatch.delenv("TERM", raising=False)
    assert progress.wanted()
    assert not progress.wanted(json_output=True)
    assert not progress.wanted(quiet=True)
    assert progress.wanted_for(argparse.Namespace(json=False, quiet=False))
    assert not progress.wanted_for(argparse.Namespace(json=True, quiet=False))
    assert not progress.wanted_for(argparse.Namespace(quiet=True))
    monkeypatch.setenv("TERM", "dumb")
    assert not progress.wanted()


def test_not_wanted_when_stderr_is_piped_or_closed(monkeypatch):
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not progress.wanted()
    monkeypatch.setattr(sys, "stderr", None)
    assert not progress.wanted()


def _console():
    buf = io.StringIO()
    return buf, Console(file=buf, force_terminal=True, width=120, no_color=True)


def test_disabled_status_and_bar_yield_no_callback():
    with progress.status("x", str, enabled=False) as cb:
        assert cb is None
    with progress.bar("x", 3, enabled=False) as cb:
        assert cb is None


def test_status_shows_the_rendered_line_and_throttles_the_updates():
    buf, console = _console()
    rendered = []

    def render(info):
        rendered.append(info)
        return progress.search_line(info)
    with progress.status("planning cranfield", render, enabled=True, every=60, console=console) as cb:
        for i in range(1000):
            cb({"expanded": i, "generated": 3 * i, "seconds": 0.5})
        time.sleep(0.15)
    assert len(rendered) == 1                   # one update a minute at most: the first
    assert "planning cranfield: 0 expanded (0/s), 0 generated, 0.5 s" in buf.getvalue()


def test_bar_shows_done_of_total_and_the_item():
    buf, console = _console()
    with progress.bar("simulating", 53, enabled=True, every=0, console=console) as cb:
        cb({"done": 7, "item": "assemble(scara, gp_2, o76, cb1)"})
        time.sleep(0.15)
    assert "7/53" in buf.getvalue() and "assemble(scara, gp_2, o76, cb1)" in buf.getvalue()


def test_search_line():
    assert progress.search_line({"expanded": 12000, "generated": 48000, "f": 53, "g": 20, "seconds": 2.0}) \
        == "12,000 expanded (6,000/s), 48,000 generated, f=53, g=20, 2.0 s"
    assert progress.search_line({"expanded": 5}) == "5 expanded"
