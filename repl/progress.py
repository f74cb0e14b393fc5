"""Progress on the terminal for work that can take over a second.

The conventions every command follows:

- kb and sim functions that run long take a plain callback,
  `progress(info: dict)`, and call it as they go; they never import rich.
  The keys are shared: `expanded`, `generated`, `f`, `g`, `seconds` for a
  search; `done`, `total` and `item` for a sequence (task operation i of n,
  situations of a campaign).
- the command builds the callback here, inside a `with`, and passes it on:

      with progress.status("planning cranfield", progress.search_line,
                           enabled=progress.wanted_for(args)) as callback:
          result = search(..., progress=callback)

  `callback` is None when nothing is to be shown; kb code checks for None.
- nothing is shown when stderr is not a terminal (piped, CI), with --json,
  with -q, or with TERM=dumb; NO_COLOR keeps the line and drops the colour.
  The line goes to stderr, so stdout stays the result alone.
- updates are throttled (10 a second), so calling the callback per node is
  cheap.
"""
from __future__ import annotations

import errno
import os
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

Callback = Callable[[dict[str, Any]], None]


def wanted(json_output: bool = False, quiet: bool = False) -> bool:
    """Whether a progress display belongs on this stderr."""
    if json_output or quiet or os.environ.get("TERM") == "dumb":
        return False
    try:
        return sys.stderr is not None and sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def wanted_for(args: Any) -> bool:
    """`wanted` from a command's parsed arguments (`--json`, the global `-q`)."""
    return wanted(bool(getattr(args, "json", False)), bool(getattr(args, "quiet", False)))


PIPE_WIDTH = 10_000        # a console not on a terminal: no line is cut to fit 80 columns


def stdout_console(**kw: Any) -> Any:
    """The console a command prints its tables on: as wide as the terminal,
    and not cut at all when stdout is a pipe or a file (rich would fold and
    truncate to 80 columns there: `recall plan > plan.txt` lost its ops)."""
    try:
        piped = not sys.stdout.isatty()
    except (AttributeError, ValueError):
        piped = True
    return _pipe_console_class()(width=PIPE_WIDTH if piped else None, **kw)


def _pipe_console_class() -> Any:
    """rich's Console, but a closed stdout (`recall plan | head -1`) raises
    BrokenPipeError, which the command line ends with 141, instead of rich's
    SystemExit(1) -- read as "no plan", "not completed"."""
    from rich.console import Console

    class PipeConsole(Console):
        def on_broken_pipe(self) -> None:
            self.quiet = True
            raise BrokenPipeError(errno.EPIPE, "standard output was closed")
    return PipeConsole


def stderr_console(console: Any = None) -> Any:
    """The console progress is drawn on: the given one, else stderr's."""
    if console is not None:
        return console
    from rich.console import Console
    return Console(stderr=True, no_color=bool(os.environ.get("NO_COLOR")))


def _throttled(update: Callable[[dict[str, Any]], None], every: float) -> Callback:
    last = [float("-inf")]

    def callback(info: dict[str, Any]) -> None:
        now = time.monotonic()
        if now - last[0] >= every:
            last[0] = now
            update(info)
    return callback


@contextmanager
def status(label: str, render: Callable[[dict[str, Any]], str], *, enabled: bool,
           every: float = 0.1, console: Any = None) -> Iterator[Callback | None]:
    """A rich status line (a spinner and `label: render(info)`) on stderr;
    yields the callback to pass to kb, or None when nothing is to be shown."""
    if not enabled:
        yield None
        return
    with stderr_console(console).status(label) as st:
        yield _throttled(lambda info: st.update(f"{label}: {render(info)}"), every)


@contextmanager
def bar(label: str, total: int | None = None, *, enabled: bool, every: float = 0.1,
        console: Any = None) -> Iterator[Callback | None]:
    """A rich progress bar on stderr for a sequence of `total` items; the
    callback takes {"done": i, "total": n (optional), "item": text (optional)}."""
    if not enabled:
        yield None
        return
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), TextColumn("{task.fields[item]}"),
                  console=stderr_console(console), transient=True) as prog:
        task = prog.add_task(label, total=total, item="")

        def update(info: dict[str, Any]) -> None:
            prog.update(task, completed=info.get("done", 0), total=info.get("total", total),
                        item=str(info.get("item", "")))
        yield _throttled(update, every)


def search_line(info: dict[str, Any]) -> str:
    """A search's figures as one line: `1,234 expanded (5,600/s), 9,876 generated, f=53, 0.2 s`."""
    parts = []
    seconds = info.get("seconds")
    if "expanded" in info:
        rate = f" ({info['expanded'] / seconds:,.0f}/s)" if seconds else ""
        parts.append(f"{info['expanded']:,} expanded{rate}")
    if "generated" in info:
        parts.append(f"{info['generated']:,} generated")
    for key in ("f", "g"):
        if key in info:
            parts.append(f"{key}={info[key]:g}")
    if seconds is not None:
        parts.append(f"{seconds:.1f} s")
    return ", ".join(parts)
