"""Loads library.pl, the Prolog-defined part of the system predicates."""
from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .machine import Machine



@functools.lru_cache(maxsize=1)
def _library_text() -> str:
    # beside this module, as package data (importlib.resources would import
    # zipfile at every start for no gain: recall is never run from a zip)
    return Path(__file__).with_name("library.pl").read_text(encoding="utf-8")


def load(engine: Machine) -> None:
    from . import consult
    consult.install(engine)
    consult.consult_text(engine, _library_text(), "library", library=True)
