"""What can go wrong with a remote cell, in the two kinds a command tells apart.

Before a run (`CellUnavailable`): a malformed URL, nothing listening, a
server that is not a recall cell, asyncua missing -- bad input, exit 2,
nothing run. During a run (`CellLost`): no answer within the timeout, the
connection gone, an answer that is not the protocol's -- the supervisor
cannot go on, so the product stops with the "cell lost" exit code and the
message says which task operation was running.

`CellLost` derives from BaseException, as KeyboardInterrupt does, and for the
same reason: it must unwind the whole run -- the supervisor, a campaign's
per-product `except Exception` that counts crashes and goes on -- up to the
command, which reports it. Nothing in between can recover a cell it cannot
reach, and the episode store's transactions roll back on any BaseException.
"""
from __future__ import annotations

EXTRA_HINT = "pip install 'recall[opcua]'"


class CellUnavailable(Exception):
    """The remote cell cannot be used: found before anything runs (exit 2)."""


class CellLost(BaseException):
    """The link to the cell failed during a run; `task_index`/`task_label`
    name the task operation that was running and `op` the elementary one."""

    def __init__(self, url: str, reason: str, task_index: int = 0, task_label: str = "", op: str = ""):
        self.url = url
        self.reason = reason
        self.task_index = task_index
        self.task_label = task_label
        self.op = op
        super().__init__(self.message())

    def message(self) -> str:
        where = ""
        if self.task_index:
            where = f" during task operation {self.task_index} {self.task_label}"
            where += f" (elementary operation {self.op})" if self.op else ""
        return f"cell lost: {self.url}: {self.reason}{where}"

    def to_json(self) -> dict[str, object]:
        return {"url": self.url, "reason": self.reason, "task_index": self.task_index,
                "task_operation": self.task_label or None, "elementary": self.op or None}


def require_asyncua() -> None:
    """CellUnavailable (with the install command) when asyncua is missing."""
    try:
        import asyncua  # noqa: F401
    except ImportError:
        raise CellUnavailable(f"OPC UA needs the asyncua package: {EXTRA_HINT}") from None
