"""Loads library.pl, the Prolog-defined part of the system predicates."""
from __future__ import annotations

import functools
from importlib import resources

from .engine import Engine


@functools.lru_cache(maxsize=1)
def _library_text() -> str:
    return resources.files("recall.lang").joinpath("library.pl").read_text(encoding="utf-8")


def load(engine: Engine) -> None:
    from . import consult
    consult.install(engine)
    consult.consult_text(engine, _library_text(), "library", library=True)
