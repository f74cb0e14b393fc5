"""The small interface through which kb/repl drive a cell.

The supervisor depends on this protocol, not on Pymunk: a real cell
controller could implement it too.
"""
from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from .readings import Reading


@runtime_checkable
class CellProtocol(Protocol):
    t: float

    def execute(self, op: Any) -> Reading:
        """Run one elementary operation (a tuple such as ('descend',))."""
        ...

    def begin_task(self, index: int, label: str) -> None:
        """Announce the task operation (1-based) whose elementary ops follow."""
        ...

    def presence(self) -> dict[str, Any]:
        """Current presence-sensor values."""
        ...

    def snapshot(self) -> dict[str, Any]:
        """Plain-data picture of the cell for rendering."""
        ...

    def assembled(self) -> list[str]:
        """Components that the fixture's mate sensors report in place."""
        ...
