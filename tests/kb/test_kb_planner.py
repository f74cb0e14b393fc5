"""The planner: the optimal Cranfield plan, validation, admissibility, equivalence, BFS optimality."""
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.planning.planner import astar, plan_problem, plan_search, problem_of, validate
from recall.lang import writeq
from recall.lang.terms import mklist


def test_cranfield_optimal_53(cranfield_plan):
    r = cranfield_plan
    assert r.solved and r.length == 53 and r.cost == 53 and r.optimal
    assert r.initial_estimate == 53         # the estimate proves it at the root
    counts = {}
    for op in r.plan:
        counts[op.split("(")[0]] = counts.get(op.split("(")[0], 0) + 1
    assert counts["assemble"] == 17 and counts["feed_part"] == 3 and counts["set_fixture_for_product"] == 1
    assert sum(counts[k] for k in counts if k.startswith("pick")) == 17
    assert [o for o in r.plan if o.startswith("feed_part")][0].split(",")[1] == "obj_1"


def test_plan_validates(domain, cranfield_plan):
    v = validate(domain, "cranfield", cranfield_plan.plan)
    assert v.ok and v.steps == 53 and v.goal_met


def test_validate_reports_first_failing_step(domain, cranfield_plan):
    plan = list(cranfield_plan.plan)
    i = next(k for k, op in enumerate(plan) if op.startswith("assemble"))
    broken = plan[:i] + plan[i + 1:]       # drop the first assemble
    v = validate(domain, "cranfield", broken)
    assert not v.ok and v.failed_step is not None and v.failed_step > i
    assert v.condition and v.message.startswith(f"step {v.failed_step}")
    v = validate(domain, "cranfield", plan[:-1])
    assert not v.ok and v.section == "Goal" and "no_tool_attached(scara)" in v.condition
    v = validate(domain, "cranfield", ["fly(scara)"])
    assert not v.ok and v.failed_step == 1 and "no operator fly/1" in v.message


def test_validate_accepts_given_object_names(domain, cranfield_plan):
    plan = [op.replace("obj_1", "'obj_#2'") for op in cranfield_plan.plan]
    assert validate(domain, "cranfield", plan).ok


def test_estimate_admissible_along_the_plan(domain, cranfield, cranfield_plan):
    init, goal = cranfield
    s = init
    for i, step in enumerate(cranfield_plan.steps):
        assert domain.estimate(s, goal) <= 53 - i
        s = domain.apply(s, step)
    assert domain.estimate(s, goal) == 0


def test_signature_matches_kb_equivalence(engine, domain, cranfield, cranfield_plan):
    init, goal = cranfield
    a = domain.apply(init, cranfield_plan.steps[0])
    picks = [s for s in domain.applicable(init)]
    # two states differing by which peg was picked are equivalent
    from recall.lang import read_term
    s = init
    for op in ("feed_pallet(pal_2,pal_sys)", "get_tool(scara,gp_3,tp_3)"):
        _, step = domain.check_step(s, read_term(op)[0])
        s = domain.apply(s, step)
    picked = [domain.apply(s, st) for st in domain.applicable(s) if "spacer_peg" in st.text()]
    assert len(picked) == 5
    assert len({domain.signature(p) for p in picked}) == 1
    f1, f2 = (mklist(p.sorted_facts()) for p in picked[:2])
    from recall.lang.terms import Struct
    assert engine.once(Struct("equivalent_states", (f1, f2)))
    f3 = mklist(a.sorted_facts())
    assert not engine.once(Struct("equivalent_states", (f1, f3)))
    assert domain.signature(picked[0]) != domain.signature(a)
    _ = picks, goal


def test_depth_first_strategy_valid(small_engine, small_domain):
    init, goal = problem_of(small_engine, small_domain, "mini1")
    r = plan_search(small_domain, init, goal, "dfs", max_expansions=2000)
    assert r.solved and not r.optimal
    assert validate(small_domain, init, r.plan, goal).ok


def test_plan_problem_entry_point():
    r = plan_problem("cranfield")
    assert r.length == 53 and isinstance(r.plan[0], str)


def test_optimal_against_exhaustive_search(small_engine, small_domain):
    init, goal = problem_of(small_engine, small_domain, "tiny1")
    a = plan_search(small_domain, init, goal, "astar")
    b = plan_search(small_domain, init, goal, "bfs")       # uniform cost, no estimate: exhaustive
    assert a.solved and b.solved and a.cost == b.cost
    # (tiny1's states speak only of the devices its two part types use, so
    # the exhaustive space is a few hundred states)
    assert a.expanded < b.expanded / 25
    assert validate(small_domain, init, a.plan, goal).ok


def test_mini_product_plans(small_engine, small_domain):
    init, goal = problem_of(small_engine, small_domain, "mini1")
    r = astar(small_domain, init, goal)
    assert r.solved and validate(small_domain, init, r.plan, goal).ok
    assert r.cost == r.initial_estimate


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=30))
def test_random_walks_validate_and_estimate_is_admissible(domain, cranfield, choices):
    """Every step the planner generates is applicable (validate agrees), and from
    wherever a random walk ends, the estimate never exceeds the cost A* finds."""
    init, goal = cranfield
    s, plan = init, []
    for c in choices:
        succ = domain.applicable(s)
        if not succ:
            break
        step = succ[c % len(succ)]
        plan.append(step.text())
        s = domain.apply(s, step)
    assert validate(domain, init, plan).ok
    h = domain.estimate(s, goal)
    if h is not None and len(choices) % 4 == 0:
        r = astar(domain, s, goal, max_expansions=300)
        if r.solved:
            assert h <= r.cost


def test_search_reports_progress(domain, cranfield):
    init, goal = cranfield
    seen = []
    r = astar(domain, init, goal, progress=seen.append, progress_every=5)
    assert r.solved and seen
    assert {"expanded", "generated", "f", "g", "open", "seconds", "nodes_per_s"} <= set(seen[-1])
    assert seen[-1]["expanded"] >= seen[0]["expanded"]
    assert [i["expanded"] for i in seen[:3]] == [1, 6, 11]      # from the first expansion on, every 5


def test_plan_json_has_no_progress_output(tmp_path):
    import json
    import subprocess
    import sys
    out = subprocess.run([sys.executable, "-m", "recall", "plan", "--json"], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0 and json.loads(out.stdout)["length"] == 53 and out.stderr == ""


def test_a_problem_speaks_only_of_the_devices_its_part_types_use(small_engine, small_domain):
    """tiny1 (a side plate and a spacer peg) sees feeder_sp, pal_2, gp_1 and
    gp_3; the cell's other feeder, pallet and gripper stay out of its states."""
    init, _ = problem_of(small_engine, small_domain, "tiny1")
    text = {writeq(f) for f in init.facts}
    assert {"no_part_available_in_feeder(feeder_sp)", "pallet_in_system(pal_2,pal_sys)",
            "tool_in_magazine(gp_1,tp_1)", "tool_in_magazine(gp_3,tp_3)"} <= text
    assert not any(n in t for t in text for n in ("feeder_cb", "pal_1", "gp_2"))
    full, _ = problem_of(small_engine, small_domain, "cranfield")
    assert {"no_part_available_in_feeder(feeder_cb)", "pallet_in_system(pal_1,pal_sys)",
            "tool_in_magazine(gp_2,tp_2)"} <= {writeq(f) for f in full.facts}
