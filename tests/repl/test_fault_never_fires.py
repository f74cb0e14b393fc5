"""A fault spec that can never fire on the problem's product (issue 27) is
exit 2 before anything runs, naming the spec, for `recall supervise` and
`recall sim` alike; one that can fire passes."""
from __future__ import annotations

import pytest

from recall.repl.cli import main


@pytest.mark.parametrize("problem, spec, message", [
    ("cranfield", "defective:sh_o1", "sh_o1 is a gear_shaft, no part of cranfield"),
    ("cranfield", "jam:feeder_hs", "feeder_hs feeds housing, no part of cranfield"),
    ("cranfield", "empty:feeder_hs", "feeder_hs feeds housing"),
    ("cranfield", "defective:sft1@cb1", "cb1 does not sit on sft1 in cranfield (on it sit: lv1, sp2)"),
    ("gearbox", "defective:sc1", "no component of gearbox sits on sc1"),
    ("gearbox", "defective:sc_o1@sc1", "sc1 does not sit on sc_o1 in gearbox (nothing sits on a screw)"),
])
@pytest.mark.parametrize("command", ["supervise", "sim"])
def test_a_fault_that_can_never_fire_is_exit_2_before_the_run(tmp_path, capsys, problem, spec, message, command):
    store = tmp_path / "s.sqlite"
    args = [command, "--problem", problem, "--fault", "defective:sft1@lv1" if problem == "cranfield"
            else "defective:sh1@gr1", "--fault", spec, "--json"]
    if command == "supervise":
        args += ["--store", str(store), "--operator", "planner"]
    assert main(args) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert f"fault {spec!r} can never fire on {problem}: {message}" in out.err
    assert not store.exists()


def test_a_tool_no_part_of_the_product_uses_can_never_break_on_it():
    """Every shipped tool grips parts of both products: a layout whose gp_2
    grips only another product's parts."""
    from types import SimpleNamespace

    from recall.sim.faults import FaultSpecError, check_product, parse_faults
    from recall.sim.layout import MateSpec, Pose
    mate = MateSpec("a1", "axle", Pose(0, 0, 0), 0.0, 0.01, ())
    layout = SimpleNamespace(products={"p": {"a1": mate}}, pallets={}, feeders={},
                             tools={"gp_1": SimpleNamespace(grasps=frozenset({"axle"})),
                                    "gp_2": SimpleNamespace(grasps=frozenset({"wheel"}))})
    check_product(parse_faults(["toolbreak:gp_1"]), layout, "p")
    with pytest.raises(FaultSpecError, match=r"'toolbreak:gp_2' can never fire on p: p has no part gp_2 grips"):
        check_product(parse_faults(["toolbreak:gp_2"]), layout, "p")


def test_a_fault_that_fires_passes_the_check():
    from recall.repl.cell_wiring import CellWiring
    w = CellWiring()
    for problem, spec in [("cranfield", "defective:sp1@cb1"), ("cranfield", "defective:sft_o1@lv1"),
                          ("cranfield", "toolbreak:gp_3"), ("cranfield", "defective:peg_o3@self"),
                          ("gearbox", "jam:feeder_hs"), ("gearbox", "defective:hs1"), ("gearbox", "defective:sh1@gr1")]:
        assert [f.spec() for f in w.faults([spec], problem)] == [spec]
