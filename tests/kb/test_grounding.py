"""The ground task agrees with the lifted operators; grounding errors are clear."""
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.planner import domain_for, load_engine, problem_of
from recall.kb.task import NEW, GroundingError
from recall.lang import read_term

ROOT = Path(__file__).parents[2]


def _pool_feed(task, text):
    """A feed the lifted planner offers beyond the ground task's pool of new names."""
    if not text.startswith("feed_part("):
        return False
    return text[len("feed_part("):-1].split(",")[1] not in {o.name for o in task.pool}


def _walk_agrees(domain, init, goal, choices):
    task = domain.task(init, goal)
    state, bits = init, task.bits(init)
    for c in choices:
        lifted = {s.text(): s for s in domain.applicable(state)}
        ground = {task.ops[k].text(): k for k in task.applicable(bits)}
        assert set(ground) <= set(lifted)
        assert {t for t in lifted if not _pool_feed(task, t)} == set(ground)
        if not ground:
            return
        text = sorted(ground)[c % len(ground)]
        state = domain.apply(state, lifted[text])
        bits = task.apply(bits, ground[text])
        assert task.state(bits).facts == state.facts
        assert task.signature(bits) == task.signature(task.bits(state))


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=45))
def test_ground_and_lifted_agree_on_random_walks(domain, cranfield, choices):
    """From random reachable states: the same applicable operations, the same successors."""
    init, goal = cranfield
    _walk_agrees(domain, init, goal, choices)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=30))
def test_ground_and_lifted_agree_from_a_failure_state(failure_situation, choices):
    """A failure state has a defective object: the constants are decided at grounding."""
    domain, s = failure_situation
    _walk_agrees(domain, s.failure, _goal_list(s), choices)


def _goal_list(s):
    from recall.lang.terms import mklist
    from recall.lang.writer import writeq
    return mklist(sorted(s.expected.facts, key=writeq))


@pytest.fixture(scope="module")
def failure_situation():
    from recall.kb.episode_service import situation_from_file
    _, domain, s = situation_from_file(str(ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"))
    return domain, s


def test_defective_objects_are_never_grounded_into_an_assembly(failure_situation):
    domain, s = failure_situation
    task = domain.task(s.failure, _goal_list(s))
    texts = [op.text() for op in task.ops]
    assert not any(t.startswith("assemble(") and "'obj_#66'" in t for t in texts)
    assert any(t.startswith("disassemble(") and "'obj_#66'" in t for t in texts)
    # the implication of Fig. 2 is compiled: no assembly next to the defective sp1
    cb1 = [op for op in task.ops if op.text().startswith("assemble(scara,gp_2,'obj_#76',cb1")]
    assert cb1 and all(not op.applicable(task.bits(s.failure)) for op in cb1)


def test_new_objects_come_from_a_pool_in_order(domain, cranfield):
    init, goal = cranfield
    task = domain.task(init, goal)
    assert [o.name for o in task.pool] == ["obj_1", "obj_2", "obj_3"]
    feeds = {task.ops[k].text() for k in task.applicable(task.bits(init)) if task.ops[k].text().startswith("feed_part")}
    assert feeds == {"feed_part(feeder_sp,obj_1,side_plate)", "feed_part(feeder_cb,obj_1,cross_bar)"}
    assert all(f.name != NEW for f in task.state(task.bits(init)).facts)


def test_an_unreachable_fact_is_reported(domain, cranfield):
    init, goal = cranfield
    task = domain.task(init, goal)
    with pytest.raises(GroundingError) as info:
        task.bits(list(init.facts) + [read_term("assembled(nothing, cranfield, fix_1)")[0]])
    assert "assembled(nothing,cranfield,fix_1)" in str(info.value)


STATE_READING_RULE = """
Frame: wave {
isa: tasklevel_operator
op_cost: 1
op_functionality: [
  wave(R, T),
  [% Info:
    held_tool(R, T)],
  [],
  [% Del-PC:
    robot_free(R)],
  [% Add-C:
    robot_free(R)] ]
get_op_expansion: expand_wave
}
held_tool(R, T) :- current_tool(R, T).
"""


def test_a_frame_that_cannot_be_grounded_is_a_clear_error(tmp_path):
    bad = tmp_path / "wave.kb"
    bad.write_text(STATE_READING_RULE)
    engine = load_engine([str(bad)])
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    with pytest.raises(GroundingError) as info:
        domain.task(init, goal)
    msg = str(info.value)
    assert f"{bad}:" in msg and "operator wave" in msg and "held_tool(" in msg and "reads the planning state" in msg
    out = subprocess.run([sys.executable, "-m", "recall", "plan", "--kb", str(bad)], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 2 and "operator wave" in out.stderr and "Traceback" not in out.stderr


# ---------------------------------------------------------------------------
# a task of the same family serves another initial state

def _fresh(domain, state, n):
    from recall.kb.grounding import Grounder
    return Grounder(domain.engine, domain.operators, domain.fluents, domain.canon.positions).ground(state.facts, n)


def _shape(task):
    return (task.facts, task.init,
            [(op.text(), op.pre, op.neg, op.nogoods, op.other, op.delete, op.add) for op in task.ops])


def _walk(domain, state, choices):
    for c in choices:
        steps = [s for s in domain.applicable(state) if not s.text().startswith("feed_part(")]
        if not steps:
            break
        state = domain.apply(state, steps[c % len(steps)])
    return state


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), max_size=12),
       st.lists(st.integers(min_value=0, max_value=10_000), max_size=12))
def test_a_rebased_task_is_the_task_grounding_gives(failure_situation, first, second):
    """Two states reached from a failure state without feeding (same
    constants, same pool): the task of one, rebased on the other, is either
    refused or exactly what grounding from the other gives."""
    from recall.kb.task_cache import rebase
    domain, s = failure_situation
    n = domain.new_objects(_goal_list(s))
    a, b = _walk(domain, s.failure, first), _walk(domain, s.failure, second)
    rebased = rebase(_fresh(domain, a, n), b.facts)
    if rebased is not None:
        assert _shape(rebased) == _shape(_fresh(domain, b, n))


def test_the_disk_cache_rebases_a_task_of_the_family_instead_of_grounding(failure_situation, tmp_path, monkeypatch):
    import recall.kb.grounding as grounding
    from recall.kb.planner import Domain
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path))
    domain, s = failure_situation
    goal = _goal_list(s)
    grounded = []
    real = grounding.Grounder.ground
    monkeypatch.setattr(grounding.Grounder, "ground", lambda self, *a: grounded.append(1) or real(self, *a))
    first = Domain(domain.engine)
    first.disk_cache, first.inert = True, domain.inert
    first.task(s.failure, goal)
    assert grounded == [1]
    moved = _walk(domain, s.failure, [0, 0])
    other = Domain(domain.engine)             # another process: only the disk cache is shared
    other.disk_cache, other.inert = True, domain.inert
    task = other.task(moved, goal)
    assert grounded == [1] and task.init == task.bits(moved)
    assert _shape(task) == _shape(_fresh(domain, moved, domain.new_objects(goal)))
