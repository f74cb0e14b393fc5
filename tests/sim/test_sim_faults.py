import pytest

from recall.sim.cell import Cell
from recall.sim.faults import FAULT_HELP, FaultSpecError, parse_fault


def test_parse_specs():
    f = parse_fault("defective:sp1@cb1")
    assert (f.kind, f.target, f.seat) == ("defective", "sp1", "cb1")
    assert parse_fault("defective:sp1").seat is None
    o = parse_fault("obstacle:0.1,-0.2,h=0.02")
    assert (o.x, o.y, o.height, o.size) == (0.1, -0.2, 0.02, 0.03)
    assert parse_fault("slip:op=12").op == 12
    assert parse_fault("toolbreak:gp_2").target == "gp_2"
    assert parse_fault("jam:feeder_cb").kind == "jam"


@pytest.mark.parametrize("spec, words", [
    ("defective", "KIND:ARGS"), ("bogus:x", "unknown kind"), ("obstacle:1", "X,Y"),
    ("obstacle:a,b", "must be a number"), ("obstacle:0,0,z=3", "unknown obstacle option"),
    ("slip:12", "op=N"), ("slip:op=0", "op=N"), ("defective:SP1@", "defective:OBJ"),
    ("toolbreak:", "KIND:ARGS"),
])
def test_malformed_spec_is_a_clear_error(spec, words):
    with pytest.raises(FaultSpecError) as e:
        parse_fault(spec)
    assert words in str(e.value) and spec in str(e.value)


def test_unknown_tool_or_feeder_rejected(layout):
    with pytest.raises(FaultSpecError, match="no tool 'gp_9'"):
        Cell(layout, ["toolbreak:gp_9"])
    with pytest.raises(FaultSpecError, match="no feeder"):
        Cell(layout, ["jam:feeder_xx"])


def test_help_documents_every_kind():
    for kind in ("defective", "obstacle", "collision", "slip", "toolbreak", "jam", "empty"):
        assert kind + ":" in FAULT_HELP


def test_defective_self_and_transfer_fraction():
    f = parse_fault("defective:obj_#76@self")
    assert (f.target, f.seat) == ("obj_#76", "self")
    c = parse_fault("collision:op=7,at=0.3")
    assert (c.op, c.at) == (7, 0.3) and c.spec() == "collision:op=7,at=0.3"


@pytest.mark.parametrize("spec", ["obstacle:nan,0", "obstacle:0,inf", "obstacle:0,0,size=nan",
                                  "obstacle:0,0,size=-1", "obstacle:0,0,h=2", "slip:op=3,at=nan",
                                  "slip:op=3,at=1.5"])
def test_fault_numbers_finite_and_in_range(spec):
    with pytest.raises(FaultSpecError):
        parse_fault(spec)
