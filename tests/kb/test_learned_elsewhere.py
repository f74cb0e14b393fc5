"""Learning from each other (issue 26): a supervisor whose retrieval found
nothing, while another supervisor on the same store learned the family,
retrieves that episode before anyone is asked."""
from __future__ import annotations

from supervisor_support import cell, wiring

from recall.kb.episodes.store import EpisodeStore
from recall.kb.supervision.demonstrators import NoDemonstrator, PlannerDemonstrator
from recall.kb.supervision.supervisor import Supervisor
from recall.repl.cell_wiring import CellWiring

FAULT = "jam:feeder_sp"


def test_an_episode_another_supervisor_stored_meanwhile_is_used(tmp_path, monkeypatch):
    path = tmp_path / "fleet.sqlite"
    other = CellWiring()                       # the other cell: an engine of its own
    real = Supervisor._from_episode
    calls = []

    def first_misses_while_the_other_learns(self, *args):
        steps = real(self, *args)
        if self.engine is other.engine:
            return steps                       # the other cell's own retrieval
        calls.append(steps)
        if len(calls) == 1:
            assert steps is None               # nothing stored yet
            with EpisodeStore(path) as store:  # meanwhile, the other cell meets the family and learns it
                sup = Supervisor(other.cell(other.faults([FAULT], "cranfield", None), 2), engine=other.engine,
                                 store=store, demonstrator=PlannerDemonstrator())
                assert sup.run().completed
                assert store.count() == 1
        return steps

    monkeypatch.setattr(Supervisor, "_from_episode", first_misses_while_the_other_learns)
    with EpisodeStore(path) as store:
        sup = Supervisor(cell([FAULT]), engine=wiring().engine, store=store, demonstrator=NoDemonstrator())
        result = sup.run()
    assert result.completed
    (f,) = result.failures
    assert f.recovered_by == "episode" and f.learned_elsewhere and not f.demonstrated
    assert len(calls) == 2 and calls[1] is not None


def test_no_second_retrieval_when_the_store_did_not_change(tmp_path, monkeypatch):
    calls = []
    real = Supervisor._from_episode
    monkeypatch.setattr(Supervisor, "_from_episode", lambda self, *a: calls.append(1) or real(self, *a))
    with EpisodeStore(tmp_path / "alone.sqlite") as store:
        sup = Supervisor(cell([FAULT]), engine=wiring().engine, store=store, demonstrator=PlannerDemonstrator())
        result = sup.run()
    assert result.completed and len(calls) == 1
    assert not result.failures[0].learned_elsewhere and result.failures[0].recovered_by == "planner"
