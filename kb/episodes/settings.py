"""Settings of the episode store read from the environment."""
from __future__ import annotations

import os


def seconds_from_env(name: str, default: float) -> float:
    """$name as seconds (0 or more), or `default` when it is unset, not a
    number, negative or NaN: a bad setting is not worth stopping a run for."""
    try:
        value = float(os.environ.get(name, default))
    except ValueError:
        return default
    return value if value >= 0 and value == value else default
