"""Recovery from other failures with only the training episode stored (§4)."""
from pathlib import Path

import pytest

from recall.kb.episodes.service import NoEpisode, recover_situation, situation_from_file
from recall.kb.episodes.situations import RecoveryGoal
from recall.kb.episodes.store import EpisodeStore
from recall.kb.planning.planner import validate

HERE = Path(__file__).parent
TRAINING = HERE.parents[1] / "kb" / "situations" / "fig4_defective_sp1.kb"


@pytest.fixture(scope="module")
def store(training_store):
    return training_store


def recover(store, name, **kw):
    engine, domain, situation = situation_from_file(str(TRAINING.parent / f"{name}.kb"))
    result, _ = recover_situation(engine, domain, situation, store, **kw)
    return domain, situation, result


def check_valid(domain, situation, result):
    """Every step applicable from the failure state; the end state equivalent to the goal."""
    assert result.solved, "no recovery plan"
    check = validate(domain, situation.failure, result.plan)
    assert check, check
    assert RecoveryGoal.of(domain, situation).reached(check.final_state)
    return [str(p) for p in result.plan]


def ops(plan, name, arg=None):
    return [p for p in plan if p.startswith(name + "(") and (arg is None or f",{arg}," in p)]


def test_the_training_case_itself(store):
    domain, s, r = recover(store, "fig4_defective_sp1")
    plan = check_valid(domain, s, r)
    assert len(plan) == 24


def test_fewer_parts_to_remove(store):
    domain, s, r = recover(store, "fewer_pegs")
    plan = check_valid(domain, s, r)
    assert len(ops(plan, "disassemble", "spacer_peg")) == 1
    assert ops(plan, "disassemble", "sp1") and plan[-1].startswith("assemble(scara,gp_3,peg_o2,peg2")


def test_more_parts_to_remove(store):
    domain, s, r = recover(store, "four_pegs")
    plan = check_valid(domain, s, r)
    assert len(ops(plan, "disassemble", "spacer_peg")) == 4
    assert len(ops(plan, "assemble", "spacer_peg")) == 4
    assert plan[-1].startswith("assemble(scara,gp_2,'obj_#2',cb1")


def test_another_defective_component_and_a_part_on_top(store):
    domain, s, r = recover(store, "defective_peg")
    plan = check_valid(domain, s, r)
    assert ops(plan, "disassemble", "cb1") and ops(plan, "disassemble", "peg1")
    new_peg = [p for p in ops(plan, "assemble", "peg1")]
    assert new_peg and "peg_o1" not in new_peg[0]               # a new peg stands for peg1
    assert plan.index(ops(plan, "disassemble", "cb1")[0]) < plan.index(ops(plan, "disassemble", "peg1")[0])


def test_no_part_to_remove_clusters_skipped(store):
    domain, s, r = recover(store, "defective_cross_bar")
    plan = check_valid(domain, s, r)
    assert ops(plan, "disassemble") == [p for p in plan if p.startswith("disassemble(") and ",cb1," in p]
    assert ops(plan, "feed_part") and "feeder_cb" in ops(plan, "feed_part")[0]


def test_other_tool_and_pallet(store):
    domain, s, r = recover(store, "shaft_lever")
    plan = check_valid(domain, s, r)
    assert ops(plan, "disassemble", "sft1") and plan[-1].startswith("assemble(scara,gp_2,lv_o1,lv1")


def test_a_part_blocks_the_parts_that_block_the_replacement(store):
    domain, s, r = recover(store, "blocking_cross_bar")
    plan = check_valid(domain, s, r)
    order = [p.split(",")[3] for p in ops(plan, "disassemble")]
    assert order.index("cb1") < order.index("peg1") and order.index("cb1") < order.index("peg2")
    assert order[-1] == "sp1"


def test_the_skeleton_guides_and_the_fallback_agrees(store):
    """The retrieved episode solves the situation itself (§4); the complete
    search without it finds a plan of the same length."""
    domain, s, guided = recover(store, "four_pegs")
    _, _, blind = recover(store, "four_pegs", guided=False)
    assert guided.solved and guided.solved_by == "skeleton"
    assert blind.solved and blind.solved_by == "fallback" and not blind.guided
    assert guided.length == blind.length
    check_valid(domain, s, blind)


def test_no_matching_episode_asks_for_a_demonstration_when_one_is_required(tmp_path):
    with EpisodeStore(tmp_path / "empty.sqlite") as empty:
        with pytest.raises(NoEpisode) as info:
            recover(empty, "fewer_pegs", require_episode=True)
    assert "demonstration" in str(info.value)


def test_no_matching_episode_is_planned_by_the_search(tmp_path):
    with EpisodeStore(tmp_path / "empty.sqlite") as empty:
        domain, s, r = recover(empty, "fewer_pegs")
    assert r.solved and r.solved_by == "search" and r.episode is None and not r.guided
    check_valid(domain, s, r)


@pytest.mark.parametrize("name", ["fig4_defective_sp1", "four_pegs", "defective_peg", "shaft_lever"])
def test_the_paper_order_lets_the_skeleton_lead_to_a_valid_plan(store, name):
    """The paper's node order (shortest skeleton rest, shortest plan, feature
    similarity; the estimate last) finds the recovery from the skeleton, as
    long as the f order's, within its share."""
    domain, s, paper = recover(store, name, order="paper")
    _, _, f = recover(store, name)
    assert paper.solved and paper.solved_by == "skeleton" and paper.length == f.length
    check_valid(domain, s, paper)


def test_the_guided_share_follows_the_order():
    from recall.kb.episodes.recovery import GUIDED_NODES, PAPER_NODES, SkeletonSearch, guided_share
    assert guided_share("f", 24, 11, 20_000) == GUIDED_NODES[0] + GUIDED_NODES[1] * 24
    assert guided_share("paper", 24, 11, 20_000) == PAPER_NODES[0] + PAPER_NODES[1] * 121
    assert guided_share("paper", 24, 100, 20_000) == 5_000          # at most a quarter of the budget
    with pytest.raises(ValueError, match="paper"):
        SkeletonSearch(None, None, None, 1, order="g")
