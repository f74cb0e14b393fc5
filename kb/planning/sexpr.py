"""S-expressions as plain data, and the one writer that prints them.

The PDDL export builds its domain and problems as trees (pddl.py) so that
no function there concatenates parentheses: a str is an atom (already
escaped by the caller -- the writer never quotes), a tuple is a list written
on one line, and a Block is a list whose items go one line each, which is
how PDDL files lay out their sections and actions.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Union

Sexp = Union[str, tuple["Sexp", ...], "Block"]


@dataclass(frozen=True)
class Block:
    """A list laid out over lines: `head` on the opening line, then each of
    `lines` (a sequence of s-expressions written side by side, e.g.
    `:effect (and ...)` or `a b - type`) on a line of its own, indented two
    more. The closing parenthesis gets a line of its own at the block's
    indentation, or ends the last line when `hang` (PDDL actions). Read
    back, a Block is just the list head + all lines' items."""
    head: tuple[Sexp, ...]
    lines: tuple[tuple[Sexp, ...], ...] = ()
    hang: bool = False

    @classmethod
    def of(cls, head: Sequence[Sexp], items: Sequence[Sexp], hang: bool = False) -> Block:
        """A block with one item a line."""
        return cls(tuple(head), tuple((x,) for x in items), hang)


def write(x: Sexp, indent: int = 0) -> str:
    """`x` as text; `indent` is the column a Block's opening line starts at
    (its inner lines and closing parenthesis are placed relative to it)."""
    if type(x) is str:
        return x
    if type(x) is tuple:
        return "(" + " ".join(write(y, indent) for y in x) + ")"
    if type(x) is Block:
        inner = indent + 2
        out = "(" + " ".join(write(y, indent) for y in x.head)
        for line in x.lines:
            out += "\n" + " " * inner + " ".join(write(y, inner) for y in line)
        return out + (")" if x.hang else "\n" + " " * indent + ")")
    raise TypeError(f"not an s-expression: {x!r}")
