"""The supervisor's closed loop on the simulated cell: the Fig. 4 story end to
end, the family recovered from the one episode without an operator, nested
failures during a recovery, the ask operator through prompt-toolkit's pipe
input, and a campaign's learning curve."""
from __future__ import annotations

import pytest
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from supervisor_support import cell, runs, wiring

from recall.kb.episodes.demonstrations import DemonstrationBook, shipped_files
from recall.kb.episodes.learning import show_episode
from recall.kb.episodes.store import EpisodeStore
from recall.kb.supervision.campaign import SupervisedCampaign
from recall.kb.supervision.demonstrators import NoDemonstrator, PlannerDemonstrator, ScriptedDemonstrator
from recall.kb.supervision.supervisor import Supervisor
from recall.lang import writeq
from recall.repl.ask_demonstrator import AskDemonstrator
from recall.repl.cell_wiring import fired, score_truth


def scripted():
    return ScriptedDemonstrator(DemonstrationBook(shipped_files()))


def supervise(c, store, operator, plan=None, progress=None):
    sup = Supervisor(c, engine=wiring().engine, store=store, demonstrator=operator, progress=progress)
    r = sup.run(plan)
    score_truth(c, r)
    return sup, r


@pytest.fixture(scope="module")
def fig4_store(tmp_path_factory):
    """A store holding the episode learned from the Fig. 5 demonstration on the cell."""
    path = tmp_path_factory.mktemp("store") / "episodes.sqlite"
    prefix, fault = runs()["fig4_defective_sp1"]
    learned = []
    with EpisodeStore(path) as store:
        c = cell([fault], seed=1)
        sup, r = supervise(c, store, scripted(), prefix,
                           lambda info: learned.append(info) if info["event"] == "learned" else None)
        yield path, r, learned, c


def test_the_fig4_story_end_to_end(fig4_store):
    path, r, learned, c = fig4_store
    assert r.completed and r.belief_matches_sensors and r.stopped is None
    assert len(r.failures) == 1
    f = r.failures[0]
    # detected and diagnosed from the readings: the side plate under the cross bar
    assert f.op.startswith("assemble(") and ",cb1," in f.op and f.elementary == "press"
    assert f.diagnosis_class == "defective_assembly" and ",sp1," in f.diagnosis
    assert f.truth == ["defective:sp1@cb1"]
    # no episode: the operator's Fig. 5 demonstration, executed on the cell and learned
    assert f.recovered_by == "operator" and f.demonstrated and f.episode is None
    assert len(f.recovery_plan) == 24
    assert f.recovery_plan[0].startswith("putdown_object(") and f.recovery_plan[-1].startswith("assemble(")
    assert sum(p.startswith("disassemble(") for p in f.recovery_plan) == 3
    assert f.learned_episode is not None and f.belief_matches_sensors
    with EpisodeStore(path) as store:
        assert store.count() == 1
    # the Fig. 7 skeleton, computed: disassemble, place, pick, assemble, a repeated cluster
    text = show_episode(learned[0]["episode"])
    assert "disassemble(" in text and "place(" in text and "[ pick(" in text and "in_contact_with" in text
    # every mate sensor on: the product is there, the defective plate on the table
    assert all(c.presence()["mates"].values())


@pytest.mark.parametrize("name", ["defective_peg", "shaft_lever"])
def test_another_fault_of_the_family_from_that_episode_with_no_operator(fig4_store, name):
    path = fig4_store[0]
    prefix, fault = runs()[name]
    with EpisodeStore(path) as store:
        before = store.count()
        c = cell([fault], seed=3)
        _, r = supervise(c, store, NoDemonstrator(), prefix)
        assert store.count() == before            # nothing new learned: no operator was asked
    assert r.completed and r.belief_matches_sensors
    (f,) = r.failures
    assert f.recovered_by == "episode" and f.episode == fig4_store[1].failures[0].learned_episode
    assert not f.demonstrated and f.truth == [fault]
    assert f.recovery_plan and f.belief_matches_sensors


def test_with_no_heuristic_the_episode_still_leads_the_supervisor(fig4_store, monkeypatch):
    """--heuristic blind --order paper reach the supervisor's recoveries: with
    no estimate at all the skeleton carries the search to the recovery."""
    import recall.kb.supervision.supervisor as supervisor_module
    asked = []
    real = supervisor_module.plan_recovery

    def spy(*args, **kw):
        asked.append((kw.get("order"), kw.get("heuristic")))
        return real(*args, **kw)

    monkeypatch.setattr(supervisor_module, "plan_recovery", spy)
    prefix, fault = runs()["defective_peg"]
    with EpisodeStore(fig4_store[0]) as store:
        sup = Supervisor(cell([fault], seed=3), engine=wiring().engine, store=store, demonstrator=NoDemonstrator(),
                         order="paper", heuristic="blind")
        r = sup.run(prefix)
    (f,) = r.failures
    assert asked and asked[0] == ("paper", "blind")
    assert r.completed and f.recovered_by == "episode" and f.belief_matches_sensors


def test_no_episode_and_no_operator_stops_the_run(tmp_path):
    prefix, fault = runs()["defective_peg"]
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        _, r = supervise(cell([fault]), store, NoDemonstrator(), prefix)
        assert store.count() == 0
    assert not r.completed and r.stopped and r.failures[0].recovered_by == "none"


def test_a_failure_during_the_recovery_is_recovered_nested(tmp_path):
    prefix, fault = runs()["fig4_defective_sp1"]
    n = len(prefix)
    # the 18th recovery step re-assembles the first peg: it slips out on its way
    c = cell([fault, f"slip:op={n + 18},at=0.5"], seed=2)
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        _, r = supervise(c, store, scripted(), prefix)
        assert store.count() == 2                   # Fig. 5 and the lost part's recovery
    assert r.completed and r.belief_matches_sensors
    outer, inner = r.failures
    assert inner.depth == 1 and inner.diagnosis_class == "part_lost" and inner.recovered_by == "operator"
    assert inner.truth == [f"slip:op={n + 18},at=0.5"]
    assert outer.recovered_by == "operator" and outer.depth == 0


def test_the_planner_plays_the_expert_and_is_learned(tmp_path):
    prefix, fault = runs()["fewer_pegs"]
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        _, r = supervise(cell([fault]), store, PlannerDemonstrator(), prefix)
        assert store.count() == 1
    (f,) = r.failures
    assert r.completed and f.recovered_by == "planner" and f.demonstrated and f.learned_episode


def pegs_plan_and_slip():
    """The nominal plan and a slip on the way to the first spacer peg's mate."""
    sup = Supervisor(cell([]), engine=wiring().engine)
    plan = sup.nominal_plan()
    i = next(k for k, op in enumerate(plan) if writeq(op).startswith("assemble(") and "spacer_peg" in writeq(op))
    return plan, i, plan[i]


def test_ask_mode_refuses_a_wrong_step_then_takes_the_right_ones(tmp_path):
    plan, i, op = pegs_plan_and_slip()
    obj = writeq(op.args[2])
    said: list[str] = []
    with create_pipe_input() as inp:
        wrong = f"pickup_part(scara,gp_2,{obj},spacer_peg)."          # gp_2 is not the tool on the arm
        inp.send_text(f"{wrong}\rdone.\rpickup_part(scara,gp_3,{obj},spacer_peg).\r{writeq(op)}.\rdone.\r")
        ask = AskDemonstrator(input=inp, output=DummyOutput(), say=said.append, picture_dir=tmp_path)
        c = cell([f"slip:op={i + 1},at=0.5"], seed=4)
        with EpisodeStore(tmp_path / "s.sqlite") as store:
            sup, r = supervise(c, store, ask, plan)
            assert store.count() == 1
    refused = [s for s in said if "refused, nothing moved" in s]
    assert len(refused) == 1 and "condition not satisfied" in refused[0]
    assert any(s.startswith("  not yet:") for s in said)          # done. before the cell is back
    assert any(s.startswith("  picture of the cell: ") for s in said) and ask.pictures[0].exists()
    (f,) = r.failures
    assert f.diagnosis_class == "part_lost" and f.recovered_by == "operator"
    assert f.recovery_plan == [f"pickup_part(scara,gp_3,{obj},spacer_peg)", writeq(op)]
    # the refused step never reached the cell: only the two right ones were dispatched
    assert r.ops_executed == len(plan) + 2 and r.completed


def test_ask_mode_ctrl_c_abandons(tmp_path):
    plan, i, op = pegs_plan_and_slip()
    with create_pipe_input() as inp:
        inp.send_text("\x03")
        ask = AskDemonstrator(input=inp, output=DummyOutput(), say=lambda s: None, picture_dir=tmp_path)
        with EpisodeStore(tmp_path / "s.sqlite") as store:
            _, r = supervise(cell([f"slip:op={i + 1}"], seed=4), store, ask, plan)
            assert store.count() == 0
    assert not r.completed and r.failures[0].recovered_by == "none"


def test_a_small_campaigns_learning_curve_does_not_increase(tmp_path):
    w = wiring()
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        camp = SupervisedCampaign(lambda specs, seed, plan: cell(specs, seed, plan), fired, w.engine, store,
                                  PlannerDemonstrator(), ["defective_seat"])
        report = camp.run(4, seed=7)
    curve = [p.interventions for p in report.products]
    assert curve == sorted(curve, reverse=True) and curve[0] == 1 and sum(curve) == len(report.families())
    assert all(p.completed for p in report.products)
    assert all(p.detected and p.diagnosed for p in report.products)
    later, total = report.later_from_episodes()
    assert total == 3 and later >= 1
    # after the first demonstration nobody is asked again: the episodes (or
    # the supervisor's own search, learned in turn) recover the rest
    assert all(f.recovered_by in ("episode", "search") and not f.demonstrated
               for p in report.products[1:] for f in p.result.failures)
    # the median recovery time per provenance, from the same failures
    import statistics
    by = report.to_json()["recovery_seconds_by"]
    assert set(by) == {"episode", "operator", "planner", "search"} and by["operator"] is None
    for who, median in by.items():
        times = [f.recovery_seconds for f in report.failures() if f.recovered_by == who]
        assert median == (round(statistics.median(times), 4) if times else None)
    assert by["planner"] is not None


@pytest.mark.parametrize("fault, first", [("jam:feeder_sp", "clear_feeder(feeder_sp)"),
                                          ("toolbreak:gp_3", "replace_gripper(gp_3)")])
def test_a_breakdown_is_repaired_by_the_demonstrated_maintenance(tmp_path, fault, first):
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        _, r = supervise(cell([fault], seed=6), store, scripted())
        assert store.count() == 1
    (f,) = r.failures
    assert r.completed and f.recovered_by == "operator" and f.recovery_plan[0] == first
    assert f.recovery_plan[1] == f.op and f.truth == [fault]


@pytest.mark.parametrize("second", ["obstacle:0.1717,0.1427,h=0.15", "collision:op=10,at=0.3"])
def test_a_foreign_object_is_taken_away_before_the_retry_and_learned(tmp_path, second):
    """The planner's recovery clears the believed foreign object first (the
    recovery goal leaves none behind, repairs run first); the episode it
    becomes recovers the next foreign object, standing or gone, with no
    repeated failure."""
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        _, first = supervise(cell(["obstacle:0.1717,0.1427,h=0.15"]), store, PlannerDemonstrator())
        _, again = supervise(cell([second], seed=3), store, NoDemonstrator())
    (f,) = first.failures
    assert first.completed and f.recovered_by == "planner" and f.learned_episode
    assert f.recovery_plan[0].startswith("remove_object(") and f.recovery_plan[-1] == f.op
    (g,) = again.failures
    assert again.completed and g.diagnosis_class == "unknown_object"
    assert g.recovered_by == "episode" and g.recovery_plan[0].startswith("remove_object(")


def test_a_recovery_no_episode_leads_to_is_the_search_s_and_is_learned(tmp_path):
    """An episode of the family matches but its skeleton cannot lead there:
    the complete search recovers, with no expert asked -- recovered_by
    "search", not "planner" (the planner playing the expert) -- and what it
    found is learned as an episode of its own."""
    from recall.lang import read_term
    prefix, fault = runs()["fig4_defective_sp1"]
    key, _ = read_term("k(assemble(R, T, O2, C2, P, Prod, F), defective_assembly(O1, C1, Prod, F), [[pick(O1), []]])")
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        store.add(key.args[0], key.args[1], key.args[2], read_term("[]")[0], source="a skeleton that does not fit")
        _, r = supervise(cell([fault], seed=1), store, NoDemonstrator(), prefix)
        assert store.count() == 2
    (f,) = r.failures
    assert r.completed and f.recovered_by == "search" and not f.demonstrated and f.learned_episode == 2
    assert r.interventions == 0


def test_an_episode_from_an_older_kb_is_skipped_with_a_warning_the_user_sees(tmp_path, capsys):
    """A stored skeleton naming an abstract operation this kb does not have:
    the supervisor skips it, recovers by the search, and the warning reaches
    the failure's record (and the JSON) and stderr."""
    from recall.lang import read_term
    from recall.repl.supervise_view import SuperviseView
    key, _ = read_term("k(assemble(R, T, O2, C2, P, Prod, F), defective_assembly(O1, C1, Prod, F), "
                       "[[frobnicate(O1), []], [assemble(O2, C2), []]])")
    prefix, fault = runs()["fig4_defective_sp1"]
    with EpisodeStore(tmp_path / "old.sqlite") as store:
        store.add(key.args[0], key.args[1], key.args[2], read_term("[]")[0], source="an older kb")
        _, r = supervise(cell([fault], seed=1), store, NoDemonstrator(), prefix,
                         SuperviseView(quiet=True, live=False))
    f = r.failures[0]
    assert f.recovered_by == "search" and r.completed
    assert f.warnings and "frobnicate" in f.warnings[0] and f.to_json()["warnings"] == f.warnings
    err = capsys.readouterr().err
    assert "warning: episode 1" in err and "frobnicate" in err


# -- an interruption stops the run; it is not a failed step (issue 28, item 6) --

def test_an_interruption_while_learning_stops_the_run_not_a_not_learned(tmp_path, monkeypatch):
    """Ctrl-C inside the engine becomes lang.errors.Interrupted: it was a
    RecallError, caught as "not learned: interrupted" and the run went on
    to exit 0; it stops the run now."""
    import recall.kb.supervision.supervisor as supervisor_module
    from recall.lang import Interrupted, RecallError

    def interrupted(*a, **k):
        raise Interrupted()
    monkeypatch.setattr(supervisor_module, "learn_recovery", interrupted)
    assert not issubclass(Interrupted, RecallError) and issubclass(Interrupted, KeyboardInterrupt)
    prefix, fault = runs()["fewer_pegs"]
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        with pytest.raises(Interrupted):
            supervise(cell([fault]), store, PlannerDemonstrator(), prefix)
        assert store.count() == 0


def test_an_interrupted_campaign_stops_and_keeps_the_products_done(tmp_path, monkeypatch):
    """It was counted as a crashed product and the campaign went on."""
    from recall.lang import Interrupted
    w = wiring()
    real = Supervisor.run
    calls = []

    def run(self, *a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise Interrupted()
        return real(self, *a, **k)
    monkeypatch.setattr(Supervisor, "run", run)
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        camp = SupervisedCampaign(lambda specs, seed, plan: cell(specs, seed, plan), fired, w.engine, store,
                                  PlannerDemonstrator(), ["defective_seat"])
        with pytest.raises(Interrupted):
            camp.run(4, seed=7)
        assert len(calls) == 2 and len(camp.report.products) == 1
        assert camp.report.products[0].crashed is None and camp.report.wall_seconds > 0
        assert store.count() == camp.report.products[0].result.failures[0].learned_episode == 1


def test_sigterm_at_the_ask_prompt_stops_the_run_ctrl_c_there_abandons(tmp_path, monkeypatch):
    """Ctrl-C typed at the recovery> prompt abandons the demonstration (the
    test above); a SIGTERM there (Interrupted) stops the command."""
    import signal

    from prompt_toolkit import PromptSession

    from recall.lang import Interrupted

    def terminated(self, *a, **k):
        raise Interrupted(signal.SIGTERM)
    monkeypatch.setattr(PromptSession, "prompt", terminated)
    plan, i, op = pegs_plan_and_slip()
    ask = AskDemonstrator(input=None, output=DummyOutput(), say=lambda s: None, picture_dir=tmp_path)
    with EpisodeStore(tmp_path / "s.sqlite") as store:
        with pytest.raises(Interrupted) as info:
            supervise(cell([f"slip:op={i + 1}"], seed=4), store, ask, plan)
        assert info.value.signum == signal.SIGTERM and store.count() == 0


def test_an_interrupt_a_physics_callback_swallowed_still_stops_the_run(tmp_path):
    """SIGINT landing inside pymunk's cffi callback is printed and dropped
    there ("Exception ignored from cffi callback"); the handler remembered
    it, and the dispatcher raises it after the elementary operation."""
    import signal

    from recall.lang.errors import Interrupted, clear_pending, note_signal
    c = cell([])
    real = c.execute
    calls = []

    def execute(e):
        calls.append(e)
        if len(calls) == 3:
            note_signal(signal.SIGINT)       # the handler ran; its exception was lost in the callback
        return real(e)
    c.execute = execute
    try:
        with EpisodeStore(tmp_path / "s.sqlite") as store, pytest.raises(Interrupted) as info:
            supervise(c, store, NoDemonstrator())
        assert info.value.signum == signal.SIGINT and len(calls) == 3
    finally:
        clear_pending()
