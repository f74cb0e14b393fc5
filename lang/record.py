"""Value records without dataclasses.

A few of lang's classes are records (fields, equality by value, a repr).
They were dataclasses; importing dataclasses brings inspect, ast, dis and
tokenize -- about a tenth of a short command's start-up -- for nothing a
hand-written __init__ does not do. A subclass names its FIELDS and writes
its __init__; equality and repr are as a dataclass's.
"""
from __future__ import annotations


class Record:
    __slots__ = ()          # a subclass without __slots__ of its own has a __dict__
    __hash__ = None         # type: ignore[assignment]   # mutable, compared by value
    FIELDS: tuple[str, ...] = ()

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return all(getattr(self, f) == getattr(other, f) for f in self.FIELDS)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({', '.join(f'{f}={getattr(self, f)!r}' for f in self.FIELDS)})"
