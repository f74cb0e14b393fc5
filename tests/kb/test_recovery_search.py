"""Recovery without situation files: deep removals, no recovery, the estimate's admissibility."""
import json
import subprocess
import sys

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from recall.kb.episodes.recovery import RecoveryProblem, plan_recovery
from recall.kb.episodes.service import episode_engine
from recall.kb.episodes.situations import GoalVocabulary, RecoveryGoal, SituationError, make_situation
from recall.kb.load import load_engine
from recall.kb.planning.planner import astar, domain_for, problem_of, validate
from recall.kb.planning.search import best_first
from recall.lang import writeq
from recall.lang.terms import Struct


@pytest.fixture(scope="module")
def kb():
    engine = episode_engine()
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "cranfield")
    plan = astar(domain, init, goal).plan
    return engine, domain, plan


def failure_at(kb, component, defective=None, diagnosis=None, observed=([], [])):
    """The situation of the nominal plan's assembly of `component` failing."""
    engine, domain, plan = kb
    i = next(k for k, op in enumerate(plan) if op.startswith("assemble(") and op.split(",")[3] == component)
    before = plan[:i]
    if diagnosis is None:
        state = validate(domain, "cranfield", before).final_state
        obj = next(f.args[1] for f in state.facts if type(f) is Struct and f.name == "represented_by"
                   and f.args[0].name == defective)
        diagnosis = f"defective_assembly({writeq(obj)}, {defective}, cranfield, fix_1)"
    return make_situation(engine, "cranfield", before, plan[i], diagnosis, observed=observed)


def solve(domain, s, **kw):
    r = plan_recovery(domain, s.failure, s.failed_op, s.diagnosis, s.expected, **kw)
    if r.solved:
        check = validate(domain, s.failure, r.plan)
        assert check, check.message
        assert RecoveryGoal.of(domain, s).reached(check.final_state)
    return r


def test_deep_removal_is_solved(kb):
    """sp1 found defective when the top plate goes on: everything above it comes off."""
    _, domain, _ = kb
    s = failure_at(kb, "sp2", defective="sp1")
    r = solve(domain, s)
    assert r.solved and r.solved_by == "fallback"        # no episode given
    removed = [op for op in r.plan if op.startswith("disassemble(")]
    assert len(removed) >= 8 and removed[-1].split(",")[3] == "sp1"
    assert r.initial_estimate <= r.length                 # admissible


def test_the_estimate_reads_the_state_by_the_roles_the_kb_gives_its_fluents(kb):
    """Which fluent says what is planning.kb's estimate_fluent/2, not the
    estimate's: without the role of assembled/3 it sees nothing assembled
    and nothing to take off (the deep removal's estimate falls from over 20
    to at most 1); a role it does not know is ignored."""
    from recall.kb.episodes.situations import goal_of
    from recall.kb.planning.estimates import fluent_roles
    _, _, plan = kb
    values = {}
    for drop in (None, "assembled/3"):
        engine = episode_engine()
        if drop:
            assert engine.once_text(f"retract(estimate_fluent({drop}, _))") is not None
        engine.once_text("assertz(estimate_fluent(object_on_table/1, on_the_floor))")
        roles = fluent_roles(engine)
        assert roles[("object_on_table", 1)] == "table"
        assert (("assembled", 3) in roles) is (drop is None)
        domain = domain_for(engine)
        s = failure_at((engine, domain, plan), "sp2", defective="sp1")
        p = RecoveryProblem(domain, s.failure, s.expected, goal_of(s, domain))
        values[drop] = p.estimate(p.start)
    assert values[None] >= 20 and values["assembled/3"] <= 1


def test_two_defective_components_at_once(kb):
    _, domain, _ = kb
    base = failure_at(kb, "cb1", defective="sp1")
    peg = next(f.args[1] for f in base.failure.facts if type(f) is Struct and f.name == "represented_by"
               and f.args[0].name == "peg1")
    s = failure_at(kb, "cb1", defective="sp1", observed=([], [Struct("defective", (peg,))]))
    r = solve(domain, s)
    assert r.solved
    new_peg1 = [op for op in r.plan if op.startswith("assemble(") and op.split(",")[3] == "peg1"]
    assert new_peg1 and writeq(peg) not in new_peg1[-1]


def test_no_spare_means_no_recovery_at_once(kb):
    _, domain, _ = kb
    s = failure_at(kb, "lv1", diagnosis="defective_part(lv_o1)")
    r = solve(domain, s)
    assert not r.solved and r.unsolvable and r.expanded == 0
    assert "lever" in r.reason and "lv_o1" in r.reason
    assert r.to_json()["unsolvable"] is True


def test_missing_pegs_mean_no_recovery(kb):
    """Five pegs for four places: two defective ones leave too few."""
    _, domain, _ = kb
    base = failure_at(kb, "cb1", defective="peg1")
    peg2 = next(f.args[1] for f in base.failure.facts if type(f) is Struct and f.name == "represented_by"
                and f.args[0].name == "peg2")
    s = failure_at(kb, "cb1", defective="peg1", observed=([], [Struct("defective", (peg2,))]))
    r = solve(domain, s)
    assert r.unsolvable and "spacer_peg" in r.reason


def test_spares_the_expected_state_keeps_out_of_stock_are_counted(kb):
    """Along the paper's depth-first plan every lock pin ends up on the table;
    with the pin being assembled defective, the expected state wants one more
    sound pin than the cell has, and no feeder supplies them: no recovery."""
    engine, domain, _ = kb
    from recall.kb.planning.planner import plan_problem
    plan = plan_problem("cranfield", engine=engine, strategy="dfs").plan
    i = next(k for k, op in enumerate(plan) if op.startswith("assemble(") and op.split(",")[3] == "p1")
    state = validate(domain, "cranfield", plan[:i]).final_state
    pins = {f.args[0] for f in state.facts if type(f) is Struct and f.name == "object_type"
            and f.args[1].name == "lock_pin"}
    assert pins <= {f.args[0] for f in state.facts if type(f) is Struct and f.name in ("object_on_table",
                                                                                      "object_in_robot")}
    s = make_situation(engine, "cranfield", plan[:i], plan[i], f"defective_part({plan[i].split(',')[2]})")
    r = solve(domain, s)
    assert r.unsolvable and "lock_pin" in r.reason and "no feeder" in r.reason and r.expanded == 0


def _depth_first_failure(kb, at, defective, also):
    """Along the paper's depth-first plan, the assembly of `at` fails with the
    components `defective` (the diagnosis) and `also` (seen at the same
    inspection) defective."""
    engine, domain, _ = kb
    from recall.kb.planning.planner import plan_problem
    plan = plan_problem("cranfield", engine=engine, strategy="dfs").plan
    i = next(k for k, op in enumerate(plan) if op.startswith("assemble(") and op.split(",")[3] == at)
    state = validate(domain, "cranfield", plan[:i]).final_state
    rep = {f.args[0].name: f.args[1] for f in state.facts if type(f) is Struct and f.name == "represented_by"}
    return make_situation(engine, "cranfield", plan[:i], plan[i],
                          f"defective_assembly({writeq(rep[defective])}, {defective}, cranfield, fix_1)",
                          observed=([], [Struct("defective", (rep[also],))]))


def test_an_object_may_go_straight_into_a_component_once_what_it_stands_on_is_back(kb):
    """Along the depth-first plan, p7 fails with peg3 and peg1 defective.
    Pin p1 must come off peg1; the optimal recovery replaces peg3 first and
    then moves p1's pin straight into p7, so p1 need not be released. The
    estimate counted it as a forced release (p7 stands on peg3, which must
    come off) and claimed a 15-step plan optimal; the optimum is 13, checked
    here by a uniform-cost search."""
    engine, domain, _ = kb
    s = _depth_first_failure(kb, "p7", "peg3", "peg1")
    vocab = GoalVocabulary.of(engine)
    p = RecoveryProblem(domain, s.failure, s.expected, RecoveryGoal.replaced_types(s.failure, vocab))
    exact = best_first(p.task, p.start, p.reached, lambda bits: 0, max_expansions=300_000)
    assert exact.solved and exact.cost == 13
    assert p.estimate(p.start) <= exact.cost
    r = solve(domain, s)
    assert r.solved and r.optimal and r.length == exact.cost


def test_a_part_short_outside_the_pallets_brings_its_pallet_in(kb):
    """Along the depth-first plan, the shaft fails to go on with sp1 and peg1
    defective: three pegs go back on, two come off sound, the third must come
    from pal_2 while pal_1 is in the system -- two pallet swaps the estimate
    counts, so it is tight (48) and A* expands few nodes."""
    _, domain, _ = kb
    s = _depth_first_failure(kb, "sft1", "sp1", "peg1")
    r = solve(domain, s, guided=False)
    assert r.solved and r.optimal and r.initial_estimate == r.length == 48
    assert r.expanded < 200


def test_the_api_takes_plain_facts_and_a_store(kb, tmp_path):
    from recall.kb.episodes.store import EpisodeStore
    _, domain, _ = kb
    s = failure_at(kb, "cb1", defective="sp1")
    with EpisodeStore(tmp_path / "empty.sqlite") as store:
        r = plan_recovery(domain, sorted(s.failure.facts, key=writeq), s.failed_op, s.diagnosis,
                          list(s.expected.facts), store)
    assert r.solved and r.solved_by == "fallback" and r.episode is None
    assert [st.text() for st in r.steps] == r.plan


def test_a_situation_that_contradicts_the_kb_is_refused(kb):
    with pytest.raises(SituationError) as info:
        failure_at(kb, "cb1", defective="sp1", observed=([], [Struct("levitating", (Struct("x", ()),))]))
    assert "not a fluent" in str(info.value)
    engine, _, plan = kb
    with pytest.raises(SituationError) as info:
        make_situation(engine, "cranfield", plan[:3], "fly(scara)", "defective_part(x)")
    assert "fly(scara)" in str(info.value)


def test_recover_cli_says_no_recovery_with_exit_5(kb, tmp_path):
    _, _, plan = kb
    i = next(k for k, op in enumerate(plan) if op.startswith("assemble(") and op.split(",")[3] == "lv1")
    f = tmp_path / "no_lever.kb"
    f.write_text(f"failure_situation(nolever, cranfield, defective_part(lv_o1), {plan[i]}).\n"
                 f"plan_before_failure(nolever, cranfield, [{', '.join(plan[:i])}]).\n")
    for extra in (["--unguided"], ["--store", str(tmp_path / "no_episodes.sqlite")]):
        out = subprocess.run([sys.executable, "-m", "recall", "recover", str(f), "--json", *extra],
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 5, out.stderr            # not 3: no demonstration can help
        data = json.loads(out.stdout)
        assert data["unsolvable"] is True and "lever" in data["reason"] and data["solved_by"] is None


# ---------------------------------------------------------------------------
# admissibility of the recovery estimate, exhaustively on a small product

@pytest.fixture(scope="module")
def mini(product_files):
    engine = load_engine(product_files + [str(p) for p in _episode_files()])
    domain = domain_for(engine)
    init, goal = problem_of(engine, domain, "mini1")
    plan = astar(domain, init, goal).plan
    return engine, domain, plan


def _episode_files():
    from recall.kb import KB_DIR
    from recall.kb.episodes.learning import EPISODE_KB
    return [KB_DIR / f for f in EPISODE_KB]


def _mini_situations(mini):
    engine, domain, plan = mini
    out = []
    for i, op in enumerate(plan):
        if not op.startswith("assemble("):
            continue
        state = validate(domain, "mini1", plan[:i]).final_state
        for f in sorted(state.facts, key=writeq):
            if type(f) is Struct and f.name == "represented_by":
                out.append(make_situation(engine, "mini1", plan[:i], op,
                                          f"defective_assembly({writeq(f.args[1])}, {writeq(f.args[0])}, mini1, fix_1)"))
        out.append(make_situation(engine, "mini1", plan[:i], op, f"defective_part({op.split(',')[2]})"))
    return out


# mini1's optimal plan with a spare side plate fed and left on the table
# before the peg goes on (as the paper's depth-first plan leaves one)
SPARE_ON_TABLE = ["feed_part(feeder_sp,obj_1,side_plate)", "set_fixture_for_product(fix_1,mini1)",
                  "feed_pallet(pal_2,pal_sys)", "get_tool(scara,gp_1,tp_1)",
                  "pick_part_from_feeder(scara,gp_1,obj_1,side_plate,feeder_sp)",
                  "feed_part(feeder_sp,obj_2,side_plate)",
                  "assemble(scara,gp_1,obj_1,sp1,side_plate,mini1,fix_1)",
                  "pick_part_from_feeder(scara,gp_1,obj_2,side_plate,feeder_sp)",
                  "putdown_object(scara,gp_1,obj_2)", "store_tool(scara,gp_1,tp_1)", "get_tool(scara,gp_3,tp_3)",
                  "pick_part_from_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)"]
PEG_ON = "assemble(scara,gp_3,peg_o1,peg1,spacer_peg,mini1,fix_1)"


def _spare_on_table(mini):
    engine = mini[0]
    return make_situation(engine, "mini1", SPARE_ON_TABLE, PEG_ON, "defective_assembly(obj_1, sp1, mini1, fix_1)")


def _plan_states(domain, s, plan):
    check = validate(domain, s.failure, plan)
    assert check, check.message
    return check.final_state


def test_a_spare_left_on_the_table_is_wanted_back_by_number(mini):
    """The expected state keeps a sound side plate on the table for later: a
    recovery may use it for sp1, but then a sound side plate -- any one, a
    fresh one from the feeder -- must be on the table at the end."""
    engine, domain, _ = mini
    s = _spare_on_table(mini)
    goal = RecoveryGoal.of(domain, s)
    assert "object_on_table(obj_2)" in {writeq(f) for f in s.expected.facts}
    off = ["disassemble(scara,gp_1,obj_1,sp1,side_plate,mini1,fix_1)", "putdown_object(scara,gp_1,obj_1)"]
    tools = ["putdown_object(scara,gp_3,peg_o1)", "store_tool(scara,gp_3,tp_3)", "get_tool(scara,gp_1,tp_1)"]
    back = ["store_tool(scara,gp_1,tp_1)", "get_tool(scara,gp_3,tp_3)", "pickup_object(scara,gp_3,peg_o1)",
            PEG_ON]
    # the spare used for sp1 and nothing left in its place: not a recovery
    consumed = tools + off + ["pickup_object(scara,gp_1,obj_2)",
                              "assemble(scara,gp_1,obj_2,sp1,side_plate,mini1,fix_1)"] + back
    assert not goal.reached(_plan_states(domain, s, consumed))
    # and the estimate sees the work left there: a feed, a pick, a putdown
    vocab = GoalVocabulary.of(engine)
    p = RecoveryProblem(domain, s.failure, s.expected, RecoveryGoal.replaced_types(s.failure, vocab))
    assert p.estimate(p.task.bits(_plan_states(domain, s, consumed))) >= 3
    # the spare used for sp1 and a fresh side plate put on the table: a recovery
    refilled = tools + off + ["pickup_object(scara,gp_1,obj_2)",
                              "assemble(scara,gp_1,obj_2,sp1,side_plate,mini1,fix_1)",
                              "feed_part(feeder_sp,obj_3,side_plate)",
                              "pick_part_from_feeder(scara,gp_1,obj_3,side_plate,feeder_sp)",
                              "putdown_object(scara,gp_1,obj_3)"] + back
    assert goal.reached(_plan_states(domain, s, refilled))
    # the spare kept and a fresh side plate used for sp1: a recovery too
    kept = tools + off + ["feed_part(feeder_sp,obj_3,side_plate)",
                          "pick_part_from_feeder(scara,gp_1,obj_3,side_plate,feeder_sp)",
                          "assemble(scara,gp_1,obj_3,sp1,side_plate,mini1,fix_1)"] + back
    assert goal.reached(_plan_states(domain, s, kept))
    r = solve(domain, s)
    assert r.solved and r.optimal and r.length == len(kept)
    assert r.initial_estimate <= r.length


# mini1's optimal plan with the next side plate fed before the first goes on:
# the expected state has the feeder loaded
FEEDER_LOADED = ["feed_part(feeder_sp,obj_1,side_plate)", "set_fixture_for_product(fix_1,mini1)",
                 "feed_pallet(pal_2,pal_sys)", "get_tool(scara,gp_1,tp_1)",
                 "pick_part_from_feeder(scara,gp_1,obj_1,side_plate,feeder_sp)",
                 "feed_part(feeder_sp,obj_2,side_plate)",
                 "assemble(scara,gp_1,obj_1,sp1,side_plate,mini1,fix_1)", "store_tool(scara,gp_1,tp_1)",
                 "get_tool(scara,gp_3,tp_3)", "pick_part_from_pallet(scara,gp_3,peg_o1,spacer_peg,pal_2,pal_sys)"]


def _feeder_loaded(mini):
    return make_situation(mini[0], "mini1", FEEDER_LOADED, PEG_ON, "defective_assembly(obj_1, sp1, mini1, fix_1)")


def test_a_feeder_loaded_in_the_expected_state_is_loaded_again_and_the_estimate_counts_it(mini):
    engine, domain, _ = mini
    s = _feeder_loaded(mini)
    goal = RecoveryGoal.of(domain, s)
    tools = ["putdown_object(scara,gp_3,peg_o1)", "store_tool(scara,gp_3,tp_3)", "get_tool(scara,gp_1,tp_1)",
             "disassemble(scara,gp_1,obj_1,sp1,side_plate,mini1,fix_1)", "putdown_object(scara,gp_1,obj_1)",
             "pick_part_from_feeder(scara,gp_1,obj_2,side_plate,feeder_sp)",
             "assemble(scara,gp_1,obj_2,sp1,side_plate,mini1,fix_1)", "store_tool(scara,gp_1,tp_1)",
             "get_tool(scara,gp_3,tp_3)", "pickup_object(scara,gp_3,peg_o1)", PEG_ON]
    emptied = _plan_states(domain, s, tools)
    assert not goal.reached(emptied)
    assert goal.reached(_plan_states(domain, s, tools + ["feed_part(feeder_sp,obj_3,side_plate)"]))
    vocab = GoalVocabulary.of(engine)
    p = RecoveryProblem(domain, s.failure, s.expected, RecoveryGoal.replaced_types(s.failure, vocab))
    assert p.estimate(p.task.bits(emptied)) >= 1
    r = solve(domain, s)
    assert r.solved and r.optimal and r.length == len(tools) + 1 and r.initial_estimate <= r.length


def test_the_pddl_goal_wants_the_spare_on_the_table_too(mini, tmp_path):
    from recall.kb.episodes.situations import write_recovery_pddl
    engine, _, _ = mini
    _, problem = write_recovery_pddl(engine, _spare_on_table(mini), str(tmp_path))
    goal = problem.read_text().split("(:goal", 1)[1]
    # a spare of the replaced type that is sound: neither defective nor out of reach
    assert ("(exists (?s0) (and (object_on_table ?s0) (object_type ?s0 side_plate) (not (defective ?s0)) "
            "(not (out_of_reach ?s0))))") in goal


def test_recovery_estimate_is_admissible_on_exhaustively_solved_cases(mini):
    engine, domain, _ = mini
    vocab = GoalVocabulary.of(engine)
    checked = 0
    for s in _mini_situations(mini) + [_spare_on_table(mini), _feeder_loaded(mini)]:
        p = RecoveryProblem(domain, s.failure, s.expected, RecoveryGoal.replaced_types(s.failure, vocab))
        if p.no_recovery():
            continue
        exact = best_first(p.task, p.start, p.reached, lambda bits: 0, max_expansions=200_000)  # uniform cost
        assert exact.solved
        # along an optimal plan, the estimate never exceeds the cost left
        bits, left = p.start, exact.cost
        for k in exact.path:
            h = p.estimate(bits)
            assert h is not None and h <= left, (s.diagnosis, writeq(p.task.ops[k].op), h, left)
            bits, left = p.task.apply(bits, k), left - p.task.ops[k].cost
        checked += 1
    assert checked >= 3


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.integers(min_value=0, max_value=10_000), min_size=1, max_size=60))
def test_compiled_estimate_is_at_least_the_kb_rule_and_admissible(domain, cranfield, choices):
    """The compiled cost_estimate never falls below planning.kb's rules (its tool
    bound is exact over every order) and never exceeds the cost A* finds."""
    init, goal = cranfield
    task = domain.task(init, goal)
    estimate = domain.estimator(task, goal)
    bits = task.bits(init)
    for c in choices:
        succ = task.successors(bits)
        if not succ:
            break
        bits = succ[c % len(succ)][1]
    compiled, rules = estimate(bits), domain.estimate(task.state(bits), goal)
    assert (compiled is None) == (rules is None)
    if compiled is not None:
        assert compiled >= rules
        r = astar(domain, task.state(bits), goal, max_expansions=400)
        if r.solved:
            assert compiled <= r.cost
