"""The relaxed reachability stated as Datalog (kb.planning.reachability)
gives the grounder's fixpoint: the same facts, the same operator instances,
the same compiled task -- on the shipped problems, on every shipped failure
situation, with the defects left to the state (family tasks), and along
random walks."""
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.load import load_engine
from recall.kb.planning import reachability
from recall.kb.planning.grounding import Grounder, deferred_constants
from recall.kb.planning.planner import domain_for, problem_of
from recall.lang.writer import writeq

ROOT = Path(__file__).parents[2]
SITUATIONS = sorted((ROOT / "kb" / "situations").glob("*.kb"))


def _shape(task):
    return ([writeq(f) for f in task.facts], task.init, task.hidden, task.deferred,
            sorted((op.text(), op.pre, op.neg, op.nogoods, op.other, op.delete, op.add) for op in task.ops))


def _grounder(domain, deferred=frozenset()):
    return Grounder(domain.engine, domain.operators, domain.fluents, domain.canon.positions, deferred)


def _agree(domain, facts, n, deferred=frozenset()):
    py = _grounder(domain, deferred).reach(facts, n)
    dl = reachability.reach(_grounder(domain, deferred), facts, n)
    assert {writeq(f) for f in dl.reached.all()} == {writeq(f) for f in py.reached.all()}
    assert {writeq(i) for i in dl.order} == {writeq(i) for i in py.order}
    assert _shape(reachability.ground(_grounder(domain, deferred), facts, n)) == \
        _shape(_grounder(domain, deferred).ground(facts, n))


@pytest.mark.parametrize("problem", ["cranfield", "gearbox"])
def test_the_program_reaches_what_the_grounder_reaches(problem):
    engine = load_engine()
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, problem)
    _agree(domain, init.facts, domain.new_objects(goal))


@pytest.mark.parametrize("path", SITUATIONS, ids=lambda p: p.stem)
def test_every_failure_situation_and_its_family(path):
    from recall.kb.episodes.service import situation_from_file
    from recall.lang.terms import mklist
    _, domain, s = situation_from_file(str(path))
    n = domain.new_objects(mklist(sorted(s.expected.facts, key=writeq)))
    _agree(domain, s.failure.facts, n)
    _agree(domain, s.failure.facts, n, deferred_constants(domain.engine))


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), max_size=25))
def test_along_random_walks(cranfield_domain, choices):
    """Many states through one consulted program (each state's facts replace
    the last's): each gives the grounder's task."""
    domain, init, n = cranfield_domain
    state = init
    for c in choices:
        steps = domain.applicable(state)
        if not steps:
            break
        state = domain.apply(state, steps[c % len(steps)])
        task = SHARED.setdefault("r", reachability.Reachability(_grounder(domain))).ground(_grounder(domain),
                                                                                         state.facts, n)
        assert _shape(task) == _shape(_grounder(domain).ground(state.facts, n))
    _agree(domain, state.facts, n)


SHARED: dict = {}


@pytest.fixture(scope="module")
def cranfield_domain():
    engine = load_engine()
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    return domain, init, domain.new_objects(goal)


def test_the_program_is_datalog_the_engine_evaluates_bottom_up(cranfield_domain):
    """Every table of the program is evaluated by the semi-naive fixpoint
    (a rule the engine could not take bottom up would be NotDatalog)."""
    from recall.lang import Engine
    from recall.lang.tabling import relation, tables
    domain, init, n = cranfield_domain
    g = _grounder(domain)
    prog = reachability.program(g)
    text = prog.text(*g.prepare(init.facts, n))
    assert "\\+ const_defective(" in text and "pool_next(obj_1, obj_2)." in text
    e = Engine()
    e.consult_text(text, "reachability.pl")
    for pred in prog.fluents:
        assert relation(e, pred) is not None
    assert all(v is not None for v in tables(e).bottom_up.values())


def test_a_condition_the_program_cannot_state_is_named(tmp_path, cranfield_domain):
    """An operator whose condition quantifies over constants (it can rule an
    instance out, but is not a negated literal): NotDatalog names it, and
    the planner grounds it by the Python fixpoint instead."""
    domain, init, n = cranfield_domain
    kb = tmp_path / "inspect.kb"
    kb.write_text(INSPECT)
    engine = load_engine([str(kb)])
    d = domain_for(engine)
    with pytest.raises(reachability.NotDatalog, match="operator inspect_tool"):
        reachability.program(_grounder(d))
    task = d.task(init, problem_of(engine, d, "cranfield")[1])
    assert any(op.text().startswith("inspect_tool(") for op in task.ops)


INSPECT = """
Frame: inspect_tool {
isa: tasklevel_operator
op_cost: 1
op_functionality: [
  inspect_tool(R,T),
  [],
  [current_tool(R,T),
   all(X, [T], not(tool_breakdown(X)))],
  [],
  [] ]
}
"""


def test_two_fluents_that_would_share_a_table_are_not_datalog():
    """'$new'/1 and a fluent new/1 would both be reached_new/1: refused
    (the planner then grounds by the Python fixpoint), where one name at two
    arities is two tables."""
    from recall.kb.planning.task import NEW
    w = reachability._Writer(None)
    assert w.reached(("at", 1)) == w.reached(("at", 2)) == "reached_at"
    assert set(w.fluents) == {("reached_at", 1), ("reached_at", 2)}
    w.reached((NEW, 1))
    with pytest.raises(reachability.NotDatalog, match="reached_new/1"):
        w.reached(("new", 1))
