"""The engine: the resolution machine with its builtins, frames and library.

The layers run one way. The floor (terms, iso_errors, dispatch) is what
everything raises from and names; the machine (machine.py) runs control
constructs; the builtins, frames, consult and the library are written
against the machine; this module assembles them into the `Engine` the rest
of recall uses. Nothing below imports this module.

The names the machine and its floor define are imported from where they
live (terms, iso_errors, dispatch, machine), not from here.
"""
from __future__ import annotations

from . import builtins, consult, frames, library
from .errors import PrologError
from .iso_errors import memory_error_term
from .machine import Machine

__all__ = ["Engine"]


class Engine(Machine):
    """A Prolog machine with its builtins, frames and (unless `load_library`
    is False) the Prolog-defined library installed."""

    def __init__(self, load_library: bool = True) -> None:
        super().__init__()
        builtins.install(self)
        frames.install(self)
        if load_library:
            library.load(self)

    def consult_file(self, path: str) -> str:
        try:
            return consult.consult_file(self, path)
        except MemoryError:
            raise PrologError(memory_error_term()) from None

    def consult_text(self, text: str, source: str = "user") -> None:
        try:
            consult.consult_text(self, text, source)
        except MemoryError:
            raise PrologError(memory_error_term()) from None
