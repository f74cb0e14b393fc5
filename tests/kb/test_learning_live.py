"""Learning from each other, live (issue 26, item 3): a supervisor waiting
for a demonstration -- the ask prompt, or any demonstrator that looks -- is
told when another cell on the same store (SQLite or PostgreSQL) stores an
episode of the failure's family, and recovers with it instead."""
from __future__ import annotations

import threading

import pytest
from pg_server import pg_url_or_skip
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from supervisor_support import cell, wiring

from recall.kb.episodes import copy_store
from recall.kb.episodes.store import EpisodeStore
from recall.kb.supervision.demonstrators import PlannerDemonstrator
from recall.kb.supervision.supervisor import Supervisor
from recall.repl.ask_demonstrator import HELP, USED, AskDemonstrator
from recall.repl.cell_wiring import CellWiring

FAULT = "jam:feeder_sp"
GENEROUS = 120          # seconds: only a test that is failing waits this long


@pytest.fixture(params=["sqlite", "postgresql"])
def location(request, tmp_path):
    return str(tmp_path / "fleet.sqlite") if request.param == "sqlite" else pg_url_or_skip()


@pytest.fixture(scope="module")
def others_episode(tmp_path_factory):
    """A store holding the episode the other cell learns of FAULT's family."""
    path = tmp_path_factory.mktemp("other") / "other.sqlite"
    other = CellWiring()
    with EpisodeStore(path) as store:
        sup = Supervisor(other.cell(other.faults([FAULT], "cranfield", None), 2), engine=other.engine,
                         store=store, demonstrator=PlannerDemonstrator())
        assert sup.run().completed and store.count() == 1
    return path


def _other_cell(others_episode, location) -> threading.Thread:
    """The other cell storing its episode, on connections of its own."""
    return threading.Thread(target=copy_store, args=(others_episode, location))


def test_the_ask_prompt_nobody_answers_is_ended_by_another_cells_episode(location, others_episode, tmp_path):
    said: list[str] = []
    done = threading.Event()
    before = set(threading.enumerate())
    other = _other_cell(others_episode, location)

    def say(line: str) -> None:
        said.append(line)
        if line == "  " + HELP:         # the prompt comes next: the other cell learns meanwhile
            other.start()

    with create_pipe_input() as inp:
        # without the watch the prompt would wait for ever: it is abandoned
        # (Ctrl-C) after a generous time instead, and the test fails
        guard = threading.Thread(target=lambda: done.wait(GENEROUS) or inp.send_text("\x03"))
        guard.start()
        ask = AskDemonstrator(input=inp, output=DummyOutput(), say=say, picture_dir=tmp_path)
        try:
            with EpisodeStore(location) as store:
                result = Supervisor(cell([FAULT]), engine=wiring().engine, store=store, demonstrator=ask).run()
        finally:
            done.set()
            guard.join()
            other.join()
    (f,) = result.failures
    assert f.recovered_by == "episode" and f.learned_elsewhere and not f.demonstrated
    assert said.count(USED) == 1 and "demonstration abandoned" not in said
    assert result.completed and f.learned_episode is None
    assert set(threading.enumerate()) == before              # the prompt looked without a thread of its own


class Waiting:
    """A demonstrator that blocks until another cell's episode comes."""

    name = "waiting"

    def __init__(self) -> None:
        self.asked = threading.Event()
        self.arrived: int | None = None

    def demonstrate(self, request):
        self.asked.set()
        self.arrived = request.arrived(GENEROUS)
        assert self.arrived is not None and request.use_arrived()
        return None


def test_a_demonstrator_that_blocks_is_given_another_cells_episode(location, others_episode):
    waiting = Waiting()
    other = _other_cell(others_episode, location)
    starter = threading.Thread(target=lambda: waiting.asked.wait(GENEROUS) and other.start())
    starter.start()
    try:
        with EpisodeStore(location) as store:
            result = Supervisor(cell([FAULT]), engine=wiring().engine, store=store, demonstrator=waiting).run()
    finally:
        waiting.asked.set()
        starter.join()
        if other.is_alive() or other.ident is not None:
            other.join()
    (f,) = result.failures
    assert f.recovered_by == "episode" and f.learned_elsewhere and f.episode == waiting.arrived
    assert result.completed


class Dispatched(Waiting):
    """A demonstrator that has dispatched a step when the other cell learns."""

    def __init__(self, others_episode, location) -> None:
        super().__init__()
        self.others_episode, self.location = others_episode, location
        self.after_a_step: int | None = -1

    def demonstrate(self, request):
        request.executed.append("a step")                  # the cell has left the failure state
        copy_store(self.others_episode, self.location)
        self.after_a_step = request.arrived(0.0)
        request.executed.clear()
        self.arrived = request.arrived(GENEROUS)            # it had come: only not taken
        return None


def test_once_a_step_was_dispatched_another_cells_episode_is_not_taken(tmp_path, others_episode):
    location = str(tmp_path / "fleet.sqlite")
    demonstrator = Dispatched(others_episode, location)
    with EpisodeStore(location) as store:
        Supervisor(cell([FAULT]), engine=wiring().engine, store=store, demonstrator=demonstrator).run()
    assert demonstrator.after_a_step is None and demonstrator.arrived is not None


def test_an_episode_that_does_not_fit_gives_the_prompt_back_with_the_half_typed_line(tmp_path):
    from prompt_toolkit.application.current import get_app

    from recall.kb.supervision.demonstrators import DemonstrationRequest, StepOutcome
    from recall.repl.ask_demonstrator import NOT_FIT

    told, typed = [], []
    done = threading.Event()

    def arrived(timeout: float) -> int | None:
        # came once the person had typed half a line
        if not told and get_app().current_buffer.text == "putdown":
            told.append(1)
            return 7
        return None

    def try_step(text: str) -> StepOutcome:
        typed.append(text)
        return StepOutcome(False, "does not apply")

    sup = Supervisor(cell([]), engine=wiring().engine)
    d = type("D", (), {"text": "d", "confidence": 1.0, "message": "", "term": None})()
    with create_pipe_input() as inp:
        def say(line: str) -> None:
            if line == NOT_FIT:
                inp.send_text("_object.\r")     # the line goes on where it was
            elif line.startswith("  refused"):
                inp.send_text("\x03")
        request = DemonstrationRequest(sup.domain, "op", d, sup.init, sup.init, set(), 0, try_step=try_step,
                                       arrived=arrived, use_arrived=lambda: False)
        guard = threading.Thread(target=lambda: done.wait(GENEROUS) or inp.send_text("\x03"))
        guard.start()
        inp.send_text("putdown")
        try:
            assert AskDemonstrator(input=inp, output=DummyOutput(), say=say).demonstrate(request) is None
        finally:
            done.set()
            guard.join()
    assert told and typed == ["putdown_object"]


# -- one demonstration per family: a claimed family is waited for -------------------------------

class Asked(PlannerDemonstrator):
    """The planner as expert, counting how often it was asked."""

    def __init__(self) -> None:
        super().__init__()
        self.times = 0

    def demonstrate(self, request):
        self.times += 1
        return super().demonstrate(request)


def _family(others_episode):
    with EpisodeStore(others_episode, readonly=True) as s:
        (e,) = list(s.all())
    return e.fop, e.fdg


def _supervised_while_claimed(location, others_episode, then, **kwargs):
    """Supervise FAULT while another supervisor holds the claim on its
    family and does `then(holder)` once this one says it waits (or at once
    when it asks): (result, progress events, the demonstrator asked)."""
    holder = EpisodeStore(location)
    assert holder.claim(*_family(others_episode))
    told = threading.Event()
    worker = threading.Thread(target=lambda: told.wait(GENEROUS) and then(holder))
    worker.start()
    asked = Asked()
    events: list[str] = []

    def progress(info):
        events.append(info["event"])
        if info["event"] == "waiting":
            told.set()
    try:
        with EpisodeStore(location) as store:
            try:
                result = Supervisor(cell([FAULT]), engine=wiring().engine, store=store, demonstrator=asked,
                                    progress=progress, **kwargs).run()
            finally:
                told.set()
    finally:
        worker.join()
        holder.close()
    return result, events, asked


def test_a_family_another_supervisor_is_demonstrating_is_waited_for_not_asked_again(location, others_episode):
    def demonstrated_there(holder):
        copy_store(others_episode, location)        # the claimant's recovery learned ...
        holder.release(*_family(others_episode))    # ... and its claim given back
    result, events, asked = _supervised_while_claimed(location, others_episode, demonstrated_there)
    (f,) = result.failures
    assert asked.times == 0 and "waiting" in events
    assert f.recovered_by == "episode" and f.learned_elsewhere and not f.demonstrated and f.waited_seconds > 0
    assert result.completed


def test_a_claimant_that_gives_up_leaves_the_family_to_the_one_that_waited(location, others_episode):
    result, _, asked = _supervised_while_claimed(location, others_episode,
                                                 lambda holder: holder.release(*_family(others_episode)))
    (f,) = result.failures
    assert asked.times == 1 and f.recovered_by == "planner" and f.waited_seconds > 0 and result.completed


def test_a_wait_that_runs_out_asks_here_and_says_so(tmp_path, others_episode):
    location = str(tmp_path / "fleet.sqlite")
    result, events, asked = _supervised_while_claimed(location, others_episode, lambda holder: None,
                                                      claim_wait=1.0)
    (f,) = result.failures
    assert asked.times == 1 and f.recovered_by == "planner" and f.waited_seconds >= 1.0
    assert any("RECALL_CLAIM_WAIT" in w for w in f.warnings) and events.count("warning") >= 1
