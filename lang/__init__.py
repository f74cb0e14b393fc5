"""The recall knowledge language: Edinburgh-syntax clauses and Golog frames,
a resolution engine to run them, and the reader/writer between text and terms."""
import sys

from .engine import Engine
from .errors import Halt, InferenceLimitExceeded, Interrupted, PrologError, PrologSyntaxError, RecallError
from .reader import read_items, read_term
from .terms import Atom, PString, Struct, Var, from_python, to_python
from .writer import write, writeq

__all__ = ["Engine", "Halt", "InferenceLimitExceeded", "Interrupted", "PrologError",
           "PrologSyntaxError", "RecallError", "read_items", "read_term", "Atom", "PString",
           "Struct", "Var", "from_python", "to_python", "write", "writeq"]

# Integers are unbounded in Prolog: reading and writing them has no digit limit.
if hasattr(sys, "set_int_max_str_digits"):
    sys.set_int_max_str_digits(0)
