"""Predicates the kb adds to the top level (repl.commands.COMMAND_PROVIDERS)."""
from __future__ import annotations

from typing import Any


def install(engine: Any, toplevel: Any = None) -> None:
    from .episode_service import install_predicates
    install_predicates(engine)
    if toplevel is not None and hasattr(toplevel, "add_help"):
        toplevel.add_help("failure_recovery_episode(FOp, FDg, Skeleton)  stored recovery episodes "
                          "(recall learn stores them)")
