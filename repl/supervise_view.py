"""What `recall supervise` and `recall demo` show while the supervisor runs.

The supervisor reports events through a plain callback (kb never imports
rich); this module turns them into a live view on a terminal -- a progress
bar over the plan, the running operation, each failure as a panel with its
diagnosis and recovery -- or into plain lines when the output is piped.
"""
from __future__ import annotations

import sys
from typing import Any

from rich.console import Console
from rich.panel import Panel

from .progress import stdout_console


def failure_panel(record: Any, title: str = "failure") -> Panel:
    lines = [f"[bold]{record.op}[/bold]  (task op {record.task_index}, elementary {record.elementary})",
             f"deviation: {record.expectation}",
             f"diagnosis: [bold]{record.diagnosis}[/bold] (confidence {record.confidence:.2f})"]
    if record.recovered_by != "none" or record.recovery_plan:
        how = {"episode": f"from episode {record.episode}", "operator": "demonstrated by the operator",
               "planner": "planned by recall's complete search, playing the expert",
               "search": "found by recall's complete search (no expert; the episodes did not fit)",
               }.get(record.recovered_by, "not recovered")
        lines.append(f"recovery: {len(record.recovery_plan)} steps, {how}, {record.recovery_seconds:.2f} s")
        for i, op in enumerate(record.recovery_plan, 1):
            lines.append(f"   {i:2d}. {op}")
    if record.learned_episode is not None:
        lines.append(f"learned: episode {record.learned_episode}")
    if record.belief_matches_sensors is not None:
        lines.append(f"belief matches the sensors: {record.belief_matches_sensors}")
    if record.message:
        lines.append(f"[yellow]{record.message}[/yellow]")
    style = "green" if record.recovered_by != "none" else "red"
    return Panel("\n".join(lines), title=f"{title} (depth {record.depth})" if record.depth else title,
                 border_style=style, expand=False)


class SuperviseView:
    """A progress callback for the supervisor: the run's lines and panels on
    `console` (stdout), nothing of them when `quiet`; on a terminal a
    transient bar over the plan on stderr (`recall.repl.progress`)."""

    def __init__(self, console: Console | None = None, live: bool = True, quiet: bool = False,
                 show_ops: bool = False, bar_console: Console | None = None) -> None:
        from . import progress
        self.console = console or stdout_console()
        self.live = live and progress.wanted(quiet=quiet)
        self.bar_console = bar_console
        self.quiet = quiet
        self.show_ops = show_ops
        self.progress: Any = None
        self.task: Any = None
        self.total = 0

    def start(self) -> None:
        if self.live:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            from . import progress
            self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                     TimeElapsedColumn(), console=progress.stderr_console(self.bar_console),
                                     transient=True, redirect_stdout=False, redirect_stderr=False)
            self.progress.start()

    def stop(self) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None
            self.task = None

    def pause(self) -> None:
        """Leave the terminal to a prompt (the ask operator)."""
        self.stop()

    def print(self, *items: Any) -> None:
        """On stdout, with the bar (on the same terminal) taken away meanwhile."""
        if self.quiet:
            return
        if self.progress is None:
            self.console.print(*items)
            return
        self.progress.stop()
        self.console.print(*items)
        self.progress.start()

    def __call__(self, info: dict[str, Any]) -> None:
        ev = info["event"]
        if ev == "plan":
            self.total = len(info["ops"])
            if self.progress is not None:
                if self.task is None:
                    self.task = self.progress.add_task("plan", total=self.total)
                else:
                    self.progress.update(self.task, total=self.total)
            if "replanned_at" in info:
                self.print(f"replanned from operation {info['replanned_at'] + 1}: {self.total} operations")
        elif ev == "op":
            if info["depth"] == 0 and self.progress is not None and self.task is not None:
                self.progress.update(self.task, completed=info["index"] - 1, description=info["op"][:60])
            elif self.progress is not None and self.task is not None:
                self.progress.update(self.task, description=f"recovery {info['index']}/{info['of']}: "
                                                            f"{info['op'][:48]}")
            if self.show_ops and not self.quiet and self.progress is None:
                self.console.print(f"{'   ' * info['depth']}{info['index']:3d}. {info['op']}", highlight=False)
        elif ev == "failure":
            r = info["record"]
            self.print(f"[red]failure[/red] of {r.op} at {r.elementary}: {r.expectation}; "
                       f"diagnosis {r.diagnosis}")
        elif ev == "waiting":
            self.print(f"another supervisor on the store is demonstrating this failure's family: waiting up to "
                       f"{info['seconds']:g} s for its episode")
        elif ev == "warning":
            # on stderr whatever the output: --json and --quiet keep stdout clean, not the user uninformed
            print(f"warning: {info['message']}", file=sys.stderr)
        elif ev in ("recovered", "unrecovered"):
            self.print(failure_panel(info["record"], "recovered" if ev == "recovered" else "unrecovered"))
        elif ev == "end" and self.progress is not None and self.task is not None:
            self.progress.update(self.task, completed=self.total)
