"""Golog frames: slots, inheritance, demons, methods, show_frame."""
import io
import re
from pathlib import Path

import pytest

from recall.lang import Engine, PrologError

FIG2 = (Path(__file__).parents[1] / "data" / "fig2_assemble_component.kb").read_text()
LAYOUT = ":- slot_layout(op_functionality, ['', 'Info:', 'Keep-PC:', 'Del-PC:', 'Add-C:']).\n"


def shown(e: Engine, goal: str) -> str:
    e.out = io.StringIO()
    assert e.once_text(goal) is not None
    return e.out.getvalue()


def values(e: Engine, query: str, var: str = "V") -> list:
    from recall.lang.writer import writeq
    return [writeq(s[var]) for s in e.solve_text(query)]


def test_show_frame_prints_fig2_and_reparses_to_the_same_frame():
    e = Engine()
    e.consult_text(LAYOUT + FIG2, "fig2.kb")
    text = shown(e, "show_frame(assemble_component)")
    assert re.sub(r"\s", "", text) == re.sub(r"\s", "", FIG2)
    assert "  [% Info:\n    object_type(Obj,Part)," in text
    again = Engine()
    again.consult_text(LAYOUT + text, "again.kb")
    assert shown(again, "show_frame(assemble_component)") == text


def test_slot_values_keep_their_variables_apart():
    e = Engine()
    e.consult_text(FIG2, "fig2.kb")
    (sol,) = list(e.solve_text("get_value(assemble_component, op_functionality, [T|_])"))
    t = sol["T"]
    assert t.name == "assemble" and len({id(a) for a in t.args}) == 7


@pytest.fixture
def zoo():
    e = Engine()
    e.consult_text("""
        Frame: resource {
        colour: grey
        tags: resource
        }
        Frame: gripper {
        isa: resource
        colour: black
        tags: tool
        }
        Frame: soft_gripper {
        isa: gripper
        isa: consumable
        }
        Frame: consumable {
        colour: orange
        lifetime: 100
        }
        Frame: gp_1 {
        instance_of: soft_gripper
        colour: blue
        }
        Frame: gp_2 {
        instance_of: soft_gripper
        }
    """, "zoo.kb")
    return e


def test_exclusive_inheritance_local_wins_then_nearest_then_first_parent(zoo):
    assert values(zoo, "get_value(gp_1, colour, V)") == ["blue"]            # local beats inherited
    assert values(zoo, "get_value(gp_2, colour, V)") == ["black"]           # nearest: gripper (2) before resource (3);
    assert values(zoo, "get_value(soft_gripper, colour, V)") == ["black"]   # gripper listed before consumable
    assert values(zoo, "get_value(gp_2, lifetime, V)") == ["100"]
    assert values(zoo, "get_local_value(gp_2, colour, V)") == []


def test_inclusive_inheritance_merges_all_ancestors(zoo):
    zoo.once_text("new_relation(part_of, transitive, inclusive)")
    zoo.once_text("new_frame(cell), new_value(cell, tags, cell), new_frame(robot), "
                  "new_value(robot, part_of, cell), new_value(robot, tags, arm)")
    assert values(zoo, "get_value(robot, tags, V)") == ["arm", "cell"]


def test_related_follows_transitive_relations(zoo):
    assert values(zoo, "related(soft_gripper, isa, V)") == ["gripper", "consumable", "resource"]
    assert values(zoo, "related(gp_1, instance_of, V)") == ["soft_gripper"]   # not transitive


def test_demons_fire_and_never_refire_on_their_own_change(zoo):
    zoo.consult_text("""
        :- dynamic log/1.
        count_up(F, S, V) :- assertz(log(added(V))), V1 is V + 1, V1 < 10, new_value(F, S, V1).
        default_speed(_, _, 42).
        changed(F, S, Old, New) :- assertz(log(changed(F, S, Old, New))).
    """, "demons.pl")
    zoo.once_text("new_demon(gp_1, counter, if_added, count_up), new_value(gp_1, counter, 1)")
    assert values(zoo, "log(V)") == ["added(1)"]                 # its own new_value did not re-fire it
    assert values(zoo, "get_local_value(gp_1, counter, V)") == ["1", "2"]
    zoo.once_text("new_demon(gripper, speed, if_needed, default_speed)")
    assert values(zoo, "get_value(gp_1, speed, V)") == ["42"]    # inherited if_needed computes a value
    zoo.once_text("new_demon(gp_1, colour, if_changed, changed), replace_value(gp_1, colour, blue, red)")
    assert "changed(gp_1,colour,blue,red)" in values(zoo, "log(V)")
    assert values(zoo, "get_value(gp_1, colour, V)") == ["red"]


def test_send_calls_the_method_the_slot_names(zoo):
    zoo.consult_text("""
        Frame: tasklevel_operator {
        get_op_expansion: default_expansion
        }
        Frame: get_tool {
        isa: tasklevel_operator
        }
        default_expansion(Frame, Args, [expand(Frame)|Args]).
    """, "ops.kb")
    assert values(zoo, "send(get_tool, get_op_expansion, [[a], V])") == ["[expand(get_tool),a]"]


def test_errors_are_clear(zoo):
    with pytest.raises(PrologError) as info:
        zoo.once_text("send(gp_1, no_such_method, [])")
    assert "no_such_method" in str(info.value)
    with pytest.raises(PrologError):
        zoo.once_text("show_frame(no_such_frame)")
    with pytest.raises(PrologError):
        zoo.once_text("new_demon(gp_1, colour, if_bogus, p)")


def test_show_frame_can_say_where_values_came_from(zoo):
    text = shown(zoo, "show_frame(gp_2, inherited)")
    assert "colour: black   % inherited from gripper" in text


def test_empty_labelled_list_prints_and_reparses():
    e = Engine()
    e.consult_text(LAYOUT + "Frame: f {\nop_functionality: [ f(X), [], [a(X)], [b(X)], [c(X)] ]\n}\n", "f.kb")
    text = shown(e, "show_frame(f)")
    assert "  [% Info:\n    ]," in text
    again = Engine()
    again.consult_text(LAYOUT + text, "again.kb")
    assert shown(again, "show_frame(f)") == text
