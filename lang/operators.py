"""The operator table: SWI-Prolog 9's defaults, extensible with op/3."""
from __future__ import annotations

from .record import Record

PREFIX_TYPES = ("fx", "fy")
INFIX_TYPES = ("xfx", "xfy", "yfx")
POSTFIX_TYPES = ("xf", "yf")

_DEFAULTS: list[tuple[int, str, list[str]]] = [
    (1200, "xfx", [":-", "-->"]),
    (1200, "fx", [":-", "?-"]),
    (1150, "fx", ["dynamic", "discontiguous", "initialization", "meta_predicate",
                  "module_transparent", "multifile", "public", "thread_local", "table"]),
    (1100, "xfy", [";", "|"]),
    (1050, "xfy", ["->", "*->"]),
    (1000, "xfy", [","]),
    (990, "xfx", [":="]),
    (900, "fy", ["\\+"]),
    (700, "xfx", ["=", "\\=", "==", "\\==", "@<", "@>", "@=<", "@>=", "=..", "is", "=@=", "\\=@=",
                  "=:=", "=\\=", "<", ">", "=<", ">=", ">:<", ":<", "as"]),
    (600, "xfy", [":"]),
    (500, "yfx", ["+", "-", "/\\", "\\/", "xor"]),
    (500, "fx", ["?"]),
    (400, "yfx", ["*", "/", "//", "rem", "mod", "div", "<<", ">>", "divmod", "rdiv"]),
    (200, "xfx", ["**"]),
    (200, "xfy", ["^"]),
    (200, "fy", ["-", "+", "\\"]),
    (100, "yfx", ["."]),
    (1, "fx", ["$"]),
]


class OpTable(Record):
    """name -> (priority, type) for each kind of operator (lang.record: not a dataclass)."""

    FIELDS = ("prefix", "infix", "postfix")

    def __init__(self, prefix: dict[str, tuple[int, str]] | None = None,
                 infix: dict[str, tuple[int, str]] | None = None,
                 postfix: dict[str, tuple[int, str]] | None = None) -> None:
        self.prefix = {} if prefix is None else prefix
        self.infix = {} if infix is None else infix
        self.postfix = {} if postfix is None else postfix

    @classmethod
    def standard(cls) -> OpTable:
        table = cls()
        for priority, kind, names in _DEFAULTS:
            for name in names:
                table.add(priority, kind, name)
        return table

    def copy(self) -> OpTable:
        return OpTable(dict(self.prefix), dict(self.infix), dict(self.postfix))

    def add(self, priority: int, kind: str, name: str) -> None:
        """op/3: priority 0 removes the definition."""
        if kind in PREFIX_TYPES:
            target = self.prefix
        elif kind in INFIX_TYPES:
            target = self.infix
        elif kind in POSTFIX_TYPES:
            target = self.postfix
        else:
            raise ValueError(f"unknown operator type {kind}")
        if priority == 0:
            target.pop(name, None)
        else:
            target[name] = (priority, kind)

    def is_op(self, name: str) -> bool:
        return name in self.prefix or name in self.infix or name in self.postfix

    def all_ops(self) -> list[tuple[int, str, str]]:
        out = []
        for table in (self.prefix, self.infix, self.postfix):
            for name, (p, k) in table.items():
                out.append((p, k, name))
        return sorted(out)


STANDARD = OpTable.standard()
