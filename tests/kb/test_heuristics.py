"""The task-only heuristics (kb/planning/heuristics.py) and the --heuristic choice."""
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from recall.kb.planning.heuristics import Relaxation, blind, relaxed_estimate
from recall.kb.planning.planner import astar, goal_facts, problem_of, validate
from recall.kb.planning.task import GroundOp, GroundTask, ones
from recall.lang.terms import Atom

ROOT = Path(__file__).parents[2]
SITUATIONS = ROOT / "kb" / "situations"


def recall(*args):
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)


def make_task(n: int, ops: list[tuple[int, int, int, int, float]], init: int = 0) -> GroundTask:
    """A ground task of n plain facts and (pre, neg, delete, add, cost) operations."""
    facts = [Atom(f"f{i}") for i in range(n)]
    gops = [GroundOp(Atom(f"op{k}"), None, pre, neg, (), (), d, a, c) for k, (pre, neg, d, a, c) in enumerate(ops)]
    return GroundTask(facts, gops, init, 0, [], {})


def relaxed_closure(task: GroundTask, bits: int) -> int:
    """Every fact reachable ignoring deletes, neg, nogoods and other: a plain fixpoint."""
    while True:
        more = bits
        for op in task.ops:
            if bits & op.pre == op.pre:
                more |= op.add
        if more == bits:
            return bits
        bits = more


def reference_h_add(task: GroundTask, bits: int, goal: list[int]) -> float | None:
    """h_add by Bellman-Ford over the facts, the definition itself."""
    inf = float("inf")
    cost = [0.0 if bits >> i & 1 else inf for i in range(len(task.facts))]
    changed = True
    while changed:
        changed = False
        for op in task.ops:
            c = op.cost + sum(cost[p] for p in ones(op.pre))
            for g in ones(op.add):
                if c < cost[g]:
                    cost[g], changed = c, True
    total = sum(cost[g] for g in goal)
    return None if total == inf else total


def apply_relaxed(task: GroundTask, bits: int, plan: list[int]) -> int:
    for k in plan:
        op = task.ops[k]
        assert bits & op.pre == op.pre, "a relaxed plan step whose preconditions do not hold"
        bits |= op.add
    return bits


# -- a hand-made task ----------------------------------------------------------

def chain() -> GroundTask:
    """f0 -a-> f1 -b-> f2, and f0 -c-> f2 at cost 5; f3 unreachable (needs f4, which nothing adds)."""
    return make_task(5, [(0b1, 0, 0, 0b10, 1), (0b10, 0b100, 0b1, 0b100, 1), (0b1, 0, 0, 0b100, 5),
                         (0b10000, 0, 0, 0b1000, 1)], init=0b1)


def test_goal_states_are_zero_and_unreachable_goals_dead_ends():
    task = chain()
    r = Relaxation(task, [2])
    assert r.h_add(0b100) == 0 and r.h_ff(0b101) == 0 and r.relaxed_plan(0b100) == []
    assert r.h_add(0b1) == 2 and r.h_ff(0b1) == 2      # the neg of b and its delete are ignored
    dead = Relaxation(task, [2, 3])
    assert dead.h_add(0b1) is None and dead.h_ff(0b1) is None and dead.relaxed_plan(0b1) is None
    assert blind(0b1) == 0 and relaxed_estimate("blind", task, [3]) is blind


def test_h_ff_counts_a_shared_operation_once():
    # one op adds both goal facts after a common first step
    task = make_task(4, [(0b1, 0, 0, 0b10, 1), (0b10, 0, 0, 0b1100, 1)], init=0b1)
    r = Relaxation(task, [2, 3])
    assert r.h_add(0b1) == 4 and r.h_ff(0b1) == 2
    assert [task.ops[k].text() for k in r.relaxed_plan(0b1)] == ["op0", "op1"]


def test_unknown_heuristic():
    with pytest.raises(ValueError):
        relaxed_estimate("bogus", chain(), [2])


# -- random small tasks --------------------------------------------------------

N = 6


@st.composite
def tasks(draw):
    mask = st.integers(0, (1 << N) - 1)
    ops = draw(st.lists(st.tuples(mask, mask, mask, mask, st.sampled_from([1.0, 2.0, 3.0])), min_size=1, max_size=9))
    bits = draw(mask)
    goal = draw(st.lists(st.integers(0, N - 1), min_size=1, max_size=3, unique=True))
    return make_task(N, ops, bits), bits, goal


@settings(max_examples=300, deadline=None)
@given(tasks())
def test_relaxation_properties(case):
    task, bits, goal = case
    r = Relaxation(task, goal)
    add, ff, plan = r.h_add(bits), r.h_ff(bits), r.relaxed_plan(bits)
    goal_mask = sum(1 << g for g in goal)
    reachable = relaxed_closure(task, bits) & goal_mask == goal_mask
    assert (add is None) == (ff is None) == (plan is None) == (not reachable)
    if not reachable:
        return
    assert add == reference_h_add(task, bits, goal)
    assert ff <= add
    assert ff == sum(task.ops[k].cost for k in plan)
    assert len(set(plan)) == len(plan)
    assert apply_relaxed(task, bits, plan) & goal_mask == goal_mask
    if bits & goal_mask == goal_mask:
        assert add == ff == 0
    else:
        assert ff >= 1


# -- the shipped problem -------------------------------------------------------

def test_on_cranfield(domain, cranfield, cranfield_plan):
    init, goal = cranfield
    task = domain.task(init, goal)
    ids = goal_facts(domain, task, goal)
    assert ids and -1 not in ids
    r = Relaxation(task, ids)
    start = task.bits(init)
    assert r.h_ff(start) >= 1 and r.h_ff(start) <= r.h_add(start)
    assert apply_relaxed(task, start, r.relaxed_plan(start)) & r.goal_mask == r.goal_mask
    end = start
    for step in cranfield_plan.steps:
        end = task.bits(domain.apply(task.state(end), step))
    assert r.h_add(end) == 0 and r.h_ff(end) == 0


def test_astar_optimal_only_when_proved(small_engine, small_domain):
    init, goal = problem_of(small_engine, small_domain, "tiny1")
    kb = astar(small_domain, init, goal, heuristic="kb")
    for h, proved in (("ff", False), ("add", False), ("blind", True)):
        r = astar(small_domain, init, goal, heuristic=h)
        assert r.solved and r.optimal is proved and r.heuristic == h
        assert validate(small_domain, init, r.plan, goal).ok
        if proved:
            assert r.cost == kb.cost


# -- the CLI ---------------------------------------------------------------------

@pytest.mark.parametrize("heuristic", ["ff", "blind"])
def test_cli_plan_heuristic(heuristic, product_files, small_engine, small_domain):
    out = recall("plan", "--kb", product_files[0], "--problem", "tiny1", "--heuristic", heuristic, "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["heuristic"] == heuristic and data["optimal"] is (heuristic == "blind")
    init, goal = problem_of(small_engine, small_domain, "tiny1")
    assert validate(small_domain, init, data["plan"], goal).ok


def test_cli_recover_ff_unguided():
    from recall.kb.episodes import RecoveryGoal
    from recall.kb.episodes.service import situation_from_file
    path = SITUATIONS / "defective_cross_bar.kb"
    out = recall("recover", str(path), "--heuristic", "ff", "--unguided", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert data["heuristic"] == "ff" and data["valid"] is True and data["solved_by"] == "fallback"
    _, domain, situation = situation_from_file(str(path))
    run = domain.replay(situation.failure, data["plan"])
    assert run.ok and RecoveryGoal.of(domain, situation).reached(run.state)


@pytest.mark.parametrize("command", [["plan"], ["recover", str(SITUATIONS / "defective_peg.kb")]])
def test_cli_unknown_heuristic_exits_2(command):
    out = recall(*command, "--heuristic", "bogus")
    assert out.returncode == 2
    assert "invalid choice: 'bogus'" in out.stderr and "'ff'" in out.stderr and "'blind'" in out.stderr
