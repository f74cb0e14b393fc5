"""Progress on the terminal for work that can take over a second.

Long-running kb functions take a plain callback (`progress(info: dict)`), so
kb never imports rich; the commands build the callback here. Nothing is shown
when stderr is not a terminal, with --json, with -q, or when NO_COLOR asks
for plain output only (then the status is still shown, without colour).
"""
from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

Callback = Callable[[dict[str, Any]], None]


def wanted(json_output: bool = False, quiet: bool = False) -> bool:
    return not json_output and not quiet and sys.stderr.isatty()


@contextmanager
def status(label: str, render: Callable[[dict[str, Any]], str], *, enabled: bool,
           every: float = 0.1) -> Iterator[Callback | None]:
    """A rich status line on stderr; yields the callback to pass to kb, or
    None when nothing is to be shown. `render(info)` makes the line's text.
    Updates are throttled to one per `every` seconds."""
    if not enabled:
        yield None
        return
    from rich.console import Console

    console = Console(stderr=True, no_color=bool(os.environ.get("NO_COLOR")))
    last = [0.0]
    with console.status(label) as st:
        def callback(info: dict[str, Any]) -> None:
            now = time.monotonic()
            if now - last[0] >= every:
                last[0] = now
                st.update(f"{label}: {render(info)}")
        yield callback
