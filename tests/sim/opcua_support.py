"""Serving a simulated cell on a free loopback port for the OPC UA tests
(in a thread of the test process), and the cells it serves."""
from __future__ import annotations

import contextlib
import socket
from collections.abc import Iterator
from typing import Any

from recall.sim.cell import Cell
from recall.sim.faults import FaultSpecError, parse_faults


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def factory(layout: Any):
    def make(specs: list[str], seed: int) -> Cell:
        try:
            return Cell(layout, parse_faults(specs), seed=seed)
        except FaultSpecError as e:
            raise ValueError(str(e)) from None
    return make


class Served:
    """A CellServer running in a loop thread of its own."""

    def __init__(self, layout: Any, faults: list[str] | None = None, seed: int = 0, **kw: Any) -> None:
        from recall.sim.opcua.link import LoopThread
        from recall.sim.opcua.server import CellServer
        self.thread = LoopThread("test-cell-server")
        self.server = CellServer(factory(layout), faults, seed, port=kw.pop("port", 0), **kw)
        self.thread.run(self.server.start(), 30)
        self.url = self.server.url

    def stop(self) -> None:
        try:
            self.thread.run(self.server.stop(), 10)
        finally:
            self.thread.close()


@contextlib.contextmanager
def served(layout: Any, faults: list[str] | None = None, seed: int = 0, **kw: Any) -> Iterator[Served]:
    s = Served(layout, faults, seed, **kw)
    try:
        yield s
    finally:
        s.stop()
