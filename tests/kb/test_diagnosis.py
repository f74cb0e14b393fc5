"""Failure diagnosis from readings: Fig. 4, localization, the model as kb data."""
import pytest
from diagnosis_support import cell_campaign, fig4_plan

from recall.kb.diagnosis.diagnoser import (
    MODEL_FILE,
    PERSON_MUST_LOOK,
    Diagnoser,
    DiagnosisError,
    Features,
    Node,
    TreeModel,
    evaluate,
    induce,
    load_model,
)
from recall.kb.diagnosis.monitoring import Monitor
from recall.lang import Engine, read_term, writeq


@pytest.fixture(scope="module")
def campaign():
    return cell_campaign()


@pytest.fixture(scope="module")
def diagnoser(campaign):
    return Diagnoser(campaign.engine, monitor=Monitor(campaign.engine))


@pytest.fixture(scope="module")
def fig4(campaign):
    return fig4_plan(campaign)


def diagnose(campaign, diagnoser, plan, spec, seed):
    ev, i = campaign.run(plan, [spec], seed, diagnoser.monitor)
    assert ev is not None
    return diagnoser.diagnose(ev, ev.task_op, plan.states[i])


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_fig4_is_diagnosed_from_the_readings(campaign, diagnoser, fig4, seed):
    plan = fig4[0]
    d = diagnose(campaign, diagnoser, plan, "defective:sp1@cb1", seed)
    assert d.text == "defective_assembly('obj_#66',sp1,cranfield,fix_1)"
    assert d.obj == "'obj_#66'" and d.locus == "sp1" and not d.unknown
    defective, _ = read_term("defective('obj_#66')")
    assert defective in d.failure_state.facts and defective not in plan.states[-2].facts
    assert d.disagreements == [] and d.confidence >= 0.6


@pytest.mark.parametrize("spec, text", [
    ("defective:peg_o1@cb1", "defective_assembly(peg_o1,peg2,cranfield,fix_1)"),
    ("defective:peg1@cb1", "defective_assembly(peg_o2,peg1,cranfield,fix_1)"),
    ("defective:obj_#76@self", "defective_part('obj_#76')"),
    ("slip:op=5,at=0.4", "part_lost('obj_#66')"),
    ("toolbreak:gp_2", "tool_failure(gp_2)"),
    ("jam:feeder_cb", "feeder_jam(feeder_cb)"),
    ("empty:feeder_sp", "feeder_empty(feeder_sp)"),
    ("collision:op=2", "unknown_object(unknown_1)"),
])
def test_localization_among_the_seats_and_other_classes(campaign, diagnoser, fig4, spec, text):
    d = diagnose(campaign, diagnoser, fig4[0], spec, 7)
    assert d.text == text
    assert d.disagreements == []


def test_a_part_lost_updates_the_state(campaign, diagnoser, fig4):
    d = diagnose(campaign, diagnoser, fig4[0], "slip:op=5,at=0.4", 8)
    facts = {writeq(f) for f in d.failure_state.facts}
    assert "object_on_table('obj_#66')" in facts and "robot_free(scara)" in facts
    assert "object_in_robot('obj_#66',scara)" not in facts


def test_low_confidence_is_an_unknown_failure(campaign, fig4):
    doubtful = TreeModel(Features(campaign.engine).names, [Node(cls="defective_assembly", confidence=0.3, support=1)])
    dx = Diagnoser(campaign.engine, doubtful)
    d = diagnose(campaign, dx, fig4[0], "defective:sp1@cb1", 1)
    assert d.unknown and d.text.startswith("unknown_failure(assemble(") and d.message == PERSON_MUST_LOOK


def test_a_class_that_does_not_fit_the_op_is_unknown(campaign, fig4):
    wrong = TreeModel(Features(campaign.engine).names, [Node(cls="feeder_jam", confidence=0.99, support=50)])
    d = diagnose(campaign, Diagnoser(campaign.engine, wrong), fig4[0], "defective:sp1@cb1", 1)
    assert d.unknown


def test_the_shipped_model_round_trips_through_the_kb_reader(campaign):
    model = load_model(MODEL_FILE)
    e = Engine()
    e.consult_text(model.to_kb(), "<model>")
    again = TreeModel.from_engine(e)
    assert again.nodes == model.nodes and again.features == model.features
    assert e.once_text("diagnosis_rule(C, Conds, Conf)") is not None
    assert e.once_text("get_value(dnode_0, if_true, X)") is not None
    assert again.info["seed"] == model.info["seed"]


def test_a_model_naming_an_unknown_diagnosis(campaign):
    bogus = TreeModel(Features(campaign.engine).names, [Node(cls="bogus_class", confidence=0.9, support=3)])
    with pytest.raises(DiagnosisError, match="unknown diagnoses: bogus_class"):
        Diagnoser(campaign.engine, bogus)


@pytest.mark.parametrize("text, words", [
    ("diagnosis_feature(0, no_such_feature).\ndiagnosis_node(0, leaf(part_lost, 0.9, 3)).\n", "other features"),
    ("diagnosis_feature(0, f).\ndiagnosis_node(0, split(g, 1.0, 1, 2)).\n", "unknown feature g"),
    ("diagnosis_feature(0, f).\n", "no diagnosis model"),
])
def test_a_bad_model_file_is_a_clear_error(campaign, tmp_path, text, words):
    p = tmp_path / "model.kb"
    p.write_text(text)
    with pytest.raises(DiagnosisError, match=words):
        Diagnoser(campaign.engine, p)


def test_a_model_file_that_does_not_parse(tmp_path):
    from recall.lang import RecallError
    p = tmp_path / "model.kb"
    p.write_text("diagnosis_node(0, leaf(\n")
    with pytest.raises(RecallError, match="model.kb:1"):
        load_model(p)


def test_a_small_campaign_trains_and_scores(campaign, diagnoser):
    train = campaign.examples(27, 3, "train", diagnoser.monitor)
    held = campaign.examples(18, 3, "heldout", diagnoser.monitor)
    assert {ex.seed for ex in train}.isdisjoint({ex.seed for ex in held})
    assert {ex.faults[0] for ex in train if not ex.faults[0].startswith(("toolbreak", "jam", "empty"))}.isdisjoint(
        ex.faults[0] for ex in held)
    model = induce(diagnoser.features, train, 3, {"command": "test"})
    score = evaluate(Diagnoser(campaign.engine, model, diagnoser.monitor), held)
    assert score.n == 18 and score.accuracy >= 0.6
    shipped = evaluate(diagnoser, held)
    assert shipped.accuracy >= 0.9 and shipped.localization >= 0.9
