"""The ground task agrees with the lifted operators; grounding errors are clear."""
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.load import load_engine
from recall.kb.planning.planner import domain_for, problem_of
from recall.kb.planning.task import NEW, GroundingError
from recall.lang import read_term

ROOT = Path(__file__).parents[2]


def _pool_feed(task, text):
    """A feed the lifted planner offers beyond the ground task's pool of new names."""
    if not text.startswith("feed_part("):
        return False
    return text[len("feed_part("):-1].split(",")[1] not in {o.name for o in task.pool}


def _walk_agrees(domain, init, goal, choices):
    _task_agrees(domain, domain.task(init, goal), init, choices)


def _task_agrees(domain, task, init, choices):
    """Along a random walk from init: the task offers the operations the
    lifted operators do (but feeds past its pool), with the same successors."""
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
    from recall.kb.episodes.service import situation_from_file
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
    from recall.kb.planning.grounding import Grounder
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


def _family(domain, state, n):
    from recall.kb.planning.grounding import Grounder, deferred_constants
    return Grounder(domain.engine, domain.operators, domain.fluents, domain.canon.positions,
                    deferred_constants(domain.engine)).ground(state.facts, n)


def _other_defect(s, obj):
    """The failure state with `obj` defective instead of the diagnosed object."""
    from recall.kb.state import State
    from recall.lang.terms import Atom, Struct
    facts = [f for f in s.failure.facts if f.name != "defective"]
    return State(facts + [Struct("defective", (Atom(obj),))])


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), max_size=12),
       st.lists(st.integers(min_value=0, max_value=10_000), max_size=12),
       st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=20))
def test_a_family_task_specialized_to_a_state_is_that_state_s_task(failure_situation, first, second, choices):
    """Two states reached from a failure state without feeding (same
    constants, same pool): the family task of one (defects left to the
    state), specialized to the other, is refused, or is what grounding the
    other gives -- the same operations as the lifted ones along a random
    walk, and the very same task when the relaxed closures agree."""
    from recall.kb.planning.task_cache import specialize
    domain, s = failure_situation
    n = domain.new_objects(_goal_list(s))
    a, b = _walk(domain, s.failure, first), _walk(domain, s.failure, second)
    task = specialize(_family(domain, a, n), b.facts, domain.canon.positions)
    if task is not None:
        _task_agrees(domain, task, b, choices)
        exact = _fresh(domain, b, n)
        assert {op.text() for op in task.ops} <= {op.text() for op in exact.ops}


@pytest.mark.parametrize("obj", ["'obj_#76'", "sft_o2", "peg_o1"])
def test_one_family_task_serves_every_defect(failure_situation, obj):
    """The family task of the diagnosed failure serves the same state with
    another object defective: no assembly of that object is left, and the
    task is the one grounding that state gives."""
    from recall.kb.planning.task_cache import specialize
    domain, s = failure_situation
    n = domain.new_objects(_goal_list(s))
    state = _other_defect(s, obj.strip("'"))
    task = specialize(_family(domain, s.failure, n), state.facts, domain.canon.positions)
    assert task is not None
    assert not any(op.text().startswith("assemble(") and f",{obj}," in op.text() for op in task.ops)
    assert _shape(task) == _shape(_fresh(domain, state, n))
    _task_agrees(domain, task, state, [0, 3, 1, 4, 1, 5, 9, 2, 6])


def test_a_deferred_constant_that_binds_a_condition_is_grounded_per_state(failure_situation, tmp_path):
    """A kb that defers a constant an operator joins on (object_type/2
    binds the part type) cannot leave it to the state: each state is
    grounded as it is, and the task is still right."""
    from recall.kb.episodes.service import situation_from_file
    extra = tmp_path / "defer.kb"
    extra.write_text("grounding_deferred(object_type/2).\n")
    engine, domain, s = situation_from_file(str(ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"))
    engine.consult_file(str(extra))
    from recall.kb.planning.planner import Domain
    fresh = Domain(engine)
    task = fresh.task(s.failure, _goal_list(s))
    assert _shape(task) == _shape(_fresh(fresh, s.failure, fresh.new_objects(_goal_list(s))))


def test_the_disk_cache_serves_the_family_instead_of_grounding(failure_situation, tmp_path, monkeypatch):
    """Processes share only the disk cache: the second state of a family --
    another point of the plan, another defect -- is cut from the first's
    family task, not grounded."""
    from recall.kb.planning.planner import Domain
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path))
    domain, s = failure_situation
    goal = _goal_list(s)
    states = [_walk(domain, s.failure, [0, 0]), _other_defect(s, "obj_#76")]
    expected = [_shape(_fresh(domain, state, domain.new_objects(goal))) for state in states]
    grounded = []
    real = Domain._grounded
    monkeypatch.setattr(Domain, "_grounded", lambda self, *a: grounded.append(1) or real(self, *a))
    first = Domain(domain.engine)
    first.disk_cache, first.inert = True, domain.inert
    first.task(s.failure, goal)
    assert grounded == [1]
    for state, shape in zip(states, expected):
        other = Domain(domain.engine)             # another process
        other.disk_cache, other.inert = True, domain.inert
        task = other.task(state, goal)
        assert grounded == [1] and task.init == task.bits(state)
        assert _shape(task) == shape


def _with_intruder(state):
    from recall.kb.state import State
    from recall.lang.terms import Atom, Struct
    intruder = Atom("unknown_1")
    return State(list(state.facts) + [Struct("object_on_table", (intruder,)),
                                      Struct("object_type", (intruder, Atom("unknown_object")))])


def test_a_state_outside_its_family_widens_the_family_once(failure_situation, monkeypatch):
    """A state with a fact its family task does not know (an intruder on
    the table) has the family grounded again from both; the next state with
    that fact is cut from the widened family, not grounded; each task is the
    one grounding its state gives."""
    from recall.kb.planning.planner import Domain
    domain, s = failure_situation
    goal = _goal_list(s)
    n = domain.new_objects(goal)
    b = _with_intruder(s.failure)
    c = _with_intruder(_walk(domain, s.failure, [0, 0]))
    grounded = []
    real = Domain._grounded
    monkeypatch.setattr(Domain, "_grounded", lambda self, *a: grounded.append(1) or real(self, *a))
    fresh = Domain(domain.engine)
    fresh.task(s.failure, goal)
    assert len(grounded) == 1
    tasks = [fresh.task(b, goal)]
    assert len(grounded) == 2                     # widened: one grounding, not one per state
    tasks.append(fresh.task(c, goal))
    assert len(grounded) == 2
    monkeypatch.setattr(Domain, "_grounded", real)
    for task, state in zip(tasks, (b, c)):
        assert task.init == task.bits(state)
        assert {op.text() for op in task.ops} == {op.text() for op in _fresh(domain, state, n).ops}
        _task_agrees(domain, task, state, [0, 3, 1, 4, 1, 5, 9, 2, 6])
