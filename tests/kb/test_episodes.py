"""Learning the training case (Figs. 4-5) gives the episode of Fig. 7."""
from pathlib import Path

import pytest

from recall.kb.episodes.clustering import Cluster
from recall.kb.episodes.generalize import DemonstrationError, generalize
from recall.kb.episodes.learning import abstraction, class_of, learn, show_episode
from recall.kb.episodes.service import situation_from_file
from recall.lang.terms import variables_of
from recall.lang.writer import Writer, writeq

KB = Path(__file__).parents[2] / "kb"
TRAINING = KB / "situations" / "fig4_defective_sp1.kb"


@pytest.fixture(scope="module")
def training():
    engine, domain, situation = situation_from_file(str(TRAINING))
    return engine, domain, situation


@pytest.fixture(scope="module")
def episode(training):
    _, domain, situation = training
    return learn(domain, situation)


def test_situation_states(training):
    _, _, s = training
    assert len(s.demonstration) == 24
    assert s.failed_op.args[3].name == "cb1"
    assert writeq(s.diagnosis) == "defective_assembly('obj_#66',sp1,cranfield,fix_1)"
    facts = {writeq(f) for f in s.failure.facts}
    assert "defective('obj_#66')" in facts and "object_in_robot('obj_#76',scara)" in facts
    assert "assembled(cb1,cranfield,fix_1)" in {writeq(f) for f in s.expected.facts}
    assert "assembled(cb1,cranfield,fix_1)" not in facts       # none of the failed op's effects


def test_generalization_keeps_one_variable_per_role(training):
    _, domain, s = training
    g = generalize(domain, s, s.demonstration)
    constants = {writeq(a) for op in g.concrete for a in op.args}
    plan_vars = {id(v) for op in g.plan for v in variables_of(op)}
    assert len(plan_vars) == len(constants) == 22
    # every occurrence of a constant is the same variable: a consistent map both ways
    seen: dict[str, int] = {}
    back: dict[int, str] = {}
    for conc, gen in zip(g.concrete, g.plan):
        for c, v in zip(conc.args, gen.args):
            assert seen.setdefault(writeq(c), id(v)) == id(v)
            assert back.setdefault(id(v), writeq(c)) == writeq(c)
    # the key shares its variables with the plan
    key_vars = g.key_vars
    assert key_vars <= plan_vars | {id(v) for v in variables_of(g.fdg)}
    obj_cb = g.fop.args[2]
    assert any(gen.args[2] is obj_cb for gen in g.plan if gen.name == "putdown_object")


def test_abstraction_drops_the_logistics(training):
    engine, domain, s = training
    g = generalize(domain, s, s.demonstration)
    abstract = [abstraction(engine, op) for op in g.plan]
    kept = [a for a in abstract if class_of(a) != "nil"]
    assert len(kept) == 15
    assert {class_of(a) for a in kept} == {"place", "disassemble", "pick", "assemble"}
    nil_ops = {op.name for op, a in zip(g.plan, abstract) if class_of(a) == "nil"}
    assert nil_ops == {"store_tool", "get_tool", "feed_part"}


def test_skeleton_has_the_structure_of_fig7(episode):
    kinds = ["C" if isinstance(i, Cluster) else "S" for i in episode.skeleton]
    assert kinds == ["S", "C", "S", "S", "S", "S", "C", "S", "S"]
    w = Writer(True, var_names=episode.names)
    ops = [[w.text(o) for o in (i.ops if isinstance(i, Cluster) else [i.op])] for i in episode.skeleton]
    assert ops[0] == ["place(Obj_cb1)"]
    assert ops[2] == ["disassemble(Obj_sp1,SP1)"] and ops[3] == ["place(Obj_sp1)"]
    assert ops[7] == ["pick(Obj_cb1)"] and ops[8] == ["assemble(Obj_cb1,CB1)"]
    first, second = episode.skeleton[1], episode.skeleton[6]
    assert [o.name for o in first.ops] == ["disassemble", "place"]
    assert [o.name for o in second.ops] == ["pick", "assemble"]
    feats = {w.text(f).split("(")[0] + "," + w.text(f).rsplit(",", 1)[1] for f in first.features}
    assert feats == {"initially_in_contact,Obj_sp1)", "assemble_after,SP1)", "assemble_before,CB1)",
                     "in_contact_with,SP1)", "in_contact_with,CB1)"}
    # pick(_)/assemble(_,SP1) of the new side plate carry object_type
    pick, assemble = episode.skeleton[4], episode.skeleton[5]
    assert w.text(assemble.op).endswith(",SP1)")
    assert [f.name for f in pick.features] == ["object_type"] == [f.name for f in assemble.features]
    assert pick.features[0].args[0] is pick.op.args[0]
    text = show_episode(episode)
    assert text.splitlines()[0] == "?- failure_recovery_episode("
    assert "[ [ disassemble(_10,_20), place(_10) ]," in text


def test_an_invalid_demonstration_is_rejected_with_the_failing_step(training):
    engine, domain, s = training
    bad = list(s.demonstration)
    bad[3], bad[2] = bad[2], bad[3]          # disassemble before the right tool is attached
    with pytest.raises(DemonstrationError) as info:
        learn(domain, s, bad)
    assert info.value.step == 3
    assert "current_tool" in str(info.value) or "condition" in str(info.value)
    with pytest.raises(DemonstrationError) as info:
        learn(domain, s, s.demonstration[:-1])  # stops short of the goal
    assert "does not reach" in str(info.value)


def test_features_are_read_from_the_kb(tmp_path):
    extra = tmp_path / "more_features.kb"
    extra.write_text("feature(same_tool_as(O, K), [object_type(O, T), object_type(K, T2), "
                     "part_tool(T, G), part_tool(T2, G)]).\n")
    engine, domain, s = situation_from_file(str(TRAINING))
    engine.consult_file(str(extra))
    ep = learn(domain, s)
    names = {f.name for item in ep.skeleton for f in item.features}
    assert "same_tool_as" in names
    assert {"initially_in_contact", "assemble_after", "object_type"} <= names   # added, not replaced
