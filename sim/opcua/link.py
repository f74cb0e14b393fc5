"""Synchronous faces for asyncua.

`LoopThread`: one event loop in a daemon thread of its own, and
`run(coro, timeout)` that waits for a coroutine from another thread: what a
server needs (it serves while the command's main thread waits for Ctrl-C).

`CallerLoop`: the supervisor's side. The supervisor is synchronous and calls
the cell hundreds of times per product, each call one OPC UA round trip, so
handing every call to another thread and back (two thread wake-ups, some
70-200 us on a loaded machine: a sixth of a call) is the cost to cut: the
caller runs the loop itself for the length of each call. Between calls a
keeper thread runs it, once the caller has been idle for `idle` seconds, so
the client's keep-alive reads and channel renewal go on while the
supervisor plans or an operator types a demonstration; the next call takes
the loop back (one hand-over, only after such a pause).
"""
from __future__ import annotations

import asyncio
import concurrent.futures
import threading
import time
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


class CallerLoop:
    """An asyncio loop run by the thread that calls `run`, and by a keeper
    thread while no call has come for `idle` seconds.

    Whoever runs the loop holds `_lock`. `run` takes it at once when the
    keeper is not running the loop (the common case: calls come every few
    milliseconds); else it resolves the future the keeper runs the loop
    until, and takes the lock when the keeper lets go. One caller thread at
    a time (the supervisor's)."""

    def __init__(self, name: str = "recall-opcua-keeper", idle: float = 0.2) -> None:
        self.loop = asyncio.new_event_loop()
        self.idle = idle
        self._lock = threading.Lock()
        self._wanted = False                 # a caller waits for the loop: the keeper leaves it alone
        self._release: asyncio.Future[None] | None = None   # what the keeper's run waits for
        self._last = time.monotonic()        # when the last call ended
        self._closing = threading.Event()
        self.keeper = threading.Thread(target=self._keep, name=name, daemon=True)
        self.keeper.start()

    def run(self, coro: Coroutine[Any, Any, T], timeout: float | None) -> T:
        """The coroutine's result; TimeoutError (the coroutine cancelled)
        when it takes longer than `timeout` seconds."""
        if not self._lock.acquire(blocking=False):
            self._take()
        try:
            if self.loop.is_closed():
                coro.close()
                raise RuntimeError("the loop is closed")
            return self._run(coro, timeout)
        finally:
            self._last = time.monotonic()
            self._lock.release()

    def _run(self, coro: Coroutine[Any, Any, T], timeout: float | None) -> T:
        # one task and a timer (asyncio.wait_for would add a task and two turns of the loop per call)
        task = self.loop.create_task(coro)
        expired: list[bool] = []
        timer = None if timeout is None else self.loop.call_later(timeout, _expire, task, expired)
        try:
            return self.loop.run_until_complete(task)
        except asyncio.CancelledError:
            if expired:
                raise TimeoutError(f"no answer within {timeout:g} s") from None
            raise
        except BaseException:                # Ctrl-C in the middle: the call is abandoned
            task.cancel()
            raise
        finally:
            if timer is not None:
                timer.cancel()

    def _take(self) -> None:
        """Take the loop from the keeper (it holds the lock)."""
        self._wanted = True
        try:
            while True:
                self._let_go()
                if self._lock.acquire(timeout=0.005):
                    return
        finally:
            self._wanted = False

    def _let_go(self) -> None:
        release = self._release
        if release is not None and not self.loop.is_closed():
            try:
                self.loop.call_soon_threadsafe(_resolve, release)
            except RuntimeError:             # the loop was closed meanwhile
                pass

    def _keep(self) -> None:
        """Run the loop while the caller is idle (until it wants it back)."""
        while not self._closing.wait(self.idle / 2):
            if self._wanted or time.monotonic() - self._last < self.idle:
                continue
            if not self._lock.acquire(blocking=False):
                continue
            try:
                if self.loop.is_closed():
                    return
                self._release = self.loop.create_future()
                if not (self._wanted or self._closing.is_set()):
                    self.loop.run_until_complete(self._release)
            finally:
                self._release = None
                self._lock.release()

    def close(self) -> None:
        """Stop the keeper, then close the loop (after the caller's last `run`)."""
        self._closing.set()
        self._let_go()
        self.keeper.join(5)
        with self._lock:
            if not self.loop.is_closed():
                self.loop.close()


def _expire(task: asyncio.Task[Any], expired: list[bool]) -> None:
    expired.append(True)
    task.cancel()


def _resolve(future: asyncio.Future[None]) -> None:
    if not future.done():
        future.set_result(None)
