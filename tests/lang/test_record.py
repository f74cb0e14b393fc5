"""lang.record: the records that were dataclasses compare and print as
dataclasses did (imported without dataclasses, issue 22)."""
from recall.lang.frames import Frame, Relation, Value
from recall.lang.operators import STANDARD, OpTable
from recall.lang.reader import Clause, FrameText, ReadContext


def test_records_compare_by_value_and_by_class():
    assert OpTable({"a": (1, "fx")}) == OpTable({"a": (1, "fx")}) != OpTable()
    assert STANDARD.copy() == STANDARD and STANDARD.copy() is not STANDARD
    assert Frame("f") == Frame("f", {}, {}, None) != Frame("g")
    assert Relation("isa") == Relation("isa", True, "exclusive") != Relation("isa", False)
    assert Value(1, {}) != Clause(1, {}, 1)                     # another class: not equal
    assert FrameText("f", [], 3) == FrameText("f", [], 3)


def test_records_print_their_fields_and_are_not_hashable():
    assert repr(Relation("isa")) == "Relation(name='isa', transitive=True, inheritance='exclusive')"
    assert repr(OpTable()) == "OpTable(prefix={}, infix={}, postfix={})"
    assert ReadContext("s", "t", OpTable()).flags == {}
    try:
        hash(Frame("f"))
    except TypeError:
        pass
    else:
        raise AssertionError("a mutable record must not be hashable")
