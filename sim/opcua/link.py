"""A synchronous face for asyncua: one event loop in a daemon thread, and
`run(coro, timeout)` that waits for a coroutine from the caller's thread.

The supervisor is synchronous and calls the cell hundreds of times per
product, so each call must cost little: a call is one handoff to the loop
(tens of microseconds) and one OPC UA round trip. The loop keeps running
between calls, so the client's keep-alive and channel renewal go on while
the supervisor thinks (or an operator types a demonstration).
"""
from __future__ import annotations

import asyncio
import concurrent.futures
import threading
from collections.abc import Coroutine
from typing import Any, TypeVar

T = TypeVar("T")


class LoopThread:
    """An asyncio loop running in a daemon thread of its own."""

    def __init__(self, name: str = "recall-opcua") -> None:
        self.loop = asyncio.new_event_loop()
        self.thread = threading.Thread(target=self.loop.run_forever, name=name, daemon=True)
        self.thread.start()

    def run(self, coro: Coroutine[Any, Any, T], timeout: float | None) -> T:
        """The coroutine's result; TimeoutError (the coroutine cancelled)
        when it takes longer than `timeout` seconds."""
        future = asyncio.run_coroutine_threadsafe(coro, self.loop)
        try:
            return future.result(timeout)
        except concurrent.futures.TimeoutError:
            future.cancel()
            raise TimeoutError(f"no answer within {timeout:g} s") from None

    def close(self) -> None:
        if self.loop.is_closed():
            return
        self.loop.call_soon_threadsafe(self.loop.stop)
        self.thread.join(5)
        if not self.thread.is_alive():
            self.loop.close()
