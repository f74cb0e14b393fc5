"""The `recovery>` prompt of the ask operator answers `help` and `?` with
what can be typed (issue 27): the words, and the kb's task operations."""
from __future__ import annotations

from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput
from supervisor_support import cell, wiring

from recall.kb.episodes.store import EpisodeStore
from recall.kb.supervision.supervisor import Supervisor
from recall.lang import writeq
from recall.repl.ask_demonstrator import AskDemonstrator


def test_help_and_question_mark_list_what_can_be_typed(tmp_path):
    sup = Supervisor(cell([]), engine=wiring().engine)
    plan = sup.nominal_plan()
    i = next(k for k, op in enumerate(plan) if writeq(op).startswith("assemble(") and "spacer_peg" in writeq(op))
    said: list[str] = []
    with create_pipe_input() as inp:
        inp.send_text("help\r?\rhelp.\r\x03")
        ask = AskDemonstrator(input=inp, output=DummyOutput(), say=said.append, picture_dir=tmp_path)
        with EpisodeStore(tmp_path / "s.sqlite") as store:
            Supervisor(cell([f"slip:op={i + 1},at=0.5"], seed=4), engine=wiring().engine, store=store,
                       demonstrator=ask).run(plan)
    assert "'help' (or '?')" in " ".join(said)
    assert said.count("  what can be typed at recovery>:") == 3
    assert not any("refused" in s for s in said)             # help is not taken for an operation
    forms = said[said.index("  the task operations of the kb:") + 1:]
    assert any(s.startswith("    putdown_object(") for s in forms)
    assert any(s.startswith("    assemble(") and "Obj" in s for s in forms)
