"""The engine: the resolution machine with its builtins, frames and library.

The layers run one way. The floor (terms, iso_errors, dispatch) is what
everything raises from and names; the machine (machine.py) runs control
constructs; the builtins, frames, consult and the library are written
against the machine; this module assembles them into the `Engine` the rest
of recall uses. Nothing below imports this module.

The names the machine and its floor define are re-exported here, so that
`from recall.lang.engine import type_error` (kb/, repl/) keeps working.
"""
from __future__ import annotations

from . import builtins, consult, frames, library
from .dispatch import (
    C_CALL,
    C_CATCH,
    C_CONJ,
    C_CUT,
    C_FAIL,
    C_FINDALL,
    C_FINDALL4,
    C_FORALL,
    C_IGNORE,
    C_ITE,
    C_NOT,
    C_ONCE,
    C_OR,
    C_SOFT,
    C_THROW,
    C_TRUE,
    CONTROL,
    K_CONTROL,
    K_DET,
    K_FLUENT,
    K_NONDET,
    K_USER,
    LAST,
    non_callable_part,
)
from .errors import PrologError
from .iso_errors import (
    PrologThrow,
    domain_error,
    evaluation_error,
    existence_error,
    indicator,
    instantiation_error,
    memory_error_term,
    permission_error,
    representation_error,
    syntax_error,
    type_error,
    uninstantiation_error,
)
from .machine import (
    CODEGEN_FACTS,
    DEFAULT_LIMIT,
    JIT_INDEX_MIN,
    PASS_THROUGH,
    Machine,
    add_args,
    check_body,
    check_goal,
    check_partial_list,
    python_error,
)
from .terms import copy_term

__all__ = [
    "Engine", "Machine", "PrologThrow", "copy_term", "LAST", "CONTROL", "K_USER", "K_DET", "K_NONDET",
    "K_CONTROL", "K_FLUENT", "C_TRUE", "C_FAIL", "C_CONJ", "C_CUT", "C_OR", "C_ITE", "C_SOFT", "C_NOT",
    "C_CALL", "C_FINDALL", "C_CATCH", "C_THROW", "C_FORALL", "C_ONCE", "C_IGNORE", "C_FINDALL4",
    "type_error", "instantiation_error", "domain_error", "existence_error", "evaluation_error",
    "memory_error_term", "representation_error", "permission_error", "uninstantiation_error",
    "syntax_error", "indicator", "non_callable_part", "check_goal", "check_body", "check_partial_list",
    "add_args", "python_error", "PASS_THROUGH", "DEFAULT_LIMIT", "CODEGEN_FACTS", "JIT_INDEX_MIN",
]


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
