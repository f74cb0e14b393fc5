"""The `ask` operator: a person demonstrates a recovery at the keyboard.

The failure is shown -- the operation, the diagnosis, the believed facts
about what it names, and a picture of the cell saved as a PNG (its path is
printed) -- then the person types task operations, one per line. Each is
checked against the believed state before anything moves: a step that does
not apply is refused with its first failing condition. A step that applies
is dispatched to the cell and monitored (a failure during it is diagnosed and
recovered like any other). `done.` ends the demonstration once the cell is
where the nominal plan expected it; Ctrl-C (or end of input) abandons it.
`help` (or `?`) lists what can be typed: these, and the task operations of
the kb, each with its arguments.

While the prompt waits, and until a step is dispatched, it looks every
LOOK_SECONDS (from prompt-toolkit's own event loop: no thread) whether
another cell on the same store learned the failure's family
(`request.arrived`, kb.episodes.store_watch). When one did, the prompt is
ended between keystrokes and the supervisor retrieves the episode; if it
recovers the failure, one line says so and the demonstration is not needed
(the line half typed is dropped); if it does not fit, the prompt comes back
with the half-typed line as it was.
"""
from __future__ import annotations

import asyncio
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from recall.kb.supervision import Demonstration, DemonstrationRequest
from recall.lang import Interrupted

LOOK_SECONDS = 0.5          # how often the prompt looks for another cell's episode of the family
ARRIVED = object()          # what a prompt ended by such an episode gives instead of a line
USED = "another cell stored an episode for this failure's family: it is used instead of a demonstration"
NOT_FIT = "  another cell stored an episode for this failure's family, but it does not recover it: go on"

HELP = ("type task operations one per line, e.g. putdown_object(scara, gp_2, obj_1).  "
        "'done.' when the cell is where the plan expected it, 'help' (or '?') for what can be typed, "
        "Ctrl-C to abandon")


def help_lines(domain: Any) -> list[str]:
    """What the prompt takes: the words, then each task operation of the kb
    as its operator's template writes it (the arguments by their names)."""
    from recall.lang import writeq
    lines = ["  what can be typed at recovery>:",
             "    OPERATION.      a ground task operation, e.g. putdown_object(scara, gp_2, obj_1). -- checked "
             "against the believed state, then run on the cell",
             "    done.           end the demonstration (once the cell is where the plan expected it)",
             "    help. or ?      this list",
             "    Ctrl-C          abandon the demonstration (Ctrl-D too)",
             "  the task operations of the kb:"]
    forms = sorted({writeq(op.template, var_names=op.varnames) for op in getattr(domain, "operators", ())})
    return lines + [f"    {form}" for form in forms]


class AskDemonstrator:
    name = "ask"

    def __init__(self, input: Any = None, output: Any = None, say: Callable[[str], None] | None = None,
                 picture_dir: str | Path | None = None) -> None:
        self.input = input
        self.output = output
        self.say = say or print
        self.picture_dir = Path(picture_dir) if picture_dir else None
        self.pictures: list[Path] = []
        self.unfinished = ""        # the line half typed when another cell's episode ended the prompt

    def picture(self, request: DemonstrationRequest) -> Path | None:
        if request.snapshot is None:
            return None
        from recall.sim.render import save_png
        folder = self.picture_dir or Path(tempfile.mkdtemp(prefix="recall-failure-"))
        path = folder / f"failure_{len(self.pictures) + 1}.png"
        save_png(request.snapshot(), path, label=f"failed: {_text(request.failed_op)}")
        self.pictures.append(path)
        return path

    def demonstrate(self, request: DemonstrationRequest) -> Demonstration | None:
        from prompt_toolkit import PromptSession

        from recall.kb.supervision import relevant_facts

        d = request.diagnosis
        self.say(f"failure of {_text(request.failed_op)}")
        self.say(f"  diagnosis: {d.text} (confidence {d.confidence:.2f})" + (f" -- {d.message}" if d.message else ""))
        path = self.picture(request)
        if path is not None:
            self.say(f"  picture of the cell: {path}")
        facts = relevant_facts(request.domain.engine, request.failure, request.failed_op, d.term)
        if facts:
            self.say("  believed: " + ", ".join(facts[:12]) + (" ..." if len(facts) > 12 else ""))
        self.say("  " + HELP)
        session: PromptSession = PromptSession(input=self.input, output=self.output)
        kept = ""
        while True:
            try:
                line = self._prompt(session, request, kept)
            except Interrupted:         # SIGTERM (the command line's handler): stops the command
                raise
            except (KeyboardInterrupt, EOFError):   # Ctrl-C typed at the prompt abandons the demonstration
                self.say("demonstration abandoned")
                return None
            kept = ""
            if line is ARRIVED:
                assert request.use_arrived is not None
                if request.use_arrived():
                    self.say(USED)
                    return None
                self.say(NOT_FIT)
                kept = self.unfinished
                continue
            text = line.strip()
            if text.endswith("."):
                text = text[:-1].strip()
            if not text:
                continue
            if text in ("help", "?"):
                for help_line in help_lines(request.domain):
                    self.say(help_line)
                continue
            if text == "done":
                assert request.goal_reached is not None
                ok, why = request.goal_reached()
                if ok:
                    return Demonstration(list(request.executed), "operator", executed=True, source="ask")
                self.say(f"  not yet: {why}")
                continue
            assert request.try_step is not None
            out = request.try_step(text)
            if not out.ok and not out.moved:
                self.say(f"  refused, nothing moved: {out.message}")
            else:
                self.say(f"  {'ok' if out.ok else 'failed'}: {out.message}")


    def _prompt(self, session: Any, request: DemonstrationRequest, default: str) -> Any:
        """One line typed at recovery>, or ARRIVED when another cell's
        episode of the family came while it was being typed."""
        if request.arrived is None:
            return session.prompt("recovery> ", default=default)

        def look() -> None:
            session.app.create_background_task(self._look(session.app, request))
        return session.prompt("recovery> ", default=default, pre_run=look)

    async def _look(self, app: Any, request: DemonstrationRequest) -> None:
        """Every LOOK_SECONDS, between keystrokes: end the prompt with ARRIVED
        once an episode came (the task is cancelled when the prompt ends)."""
        assert request.arrived is not None
        while True:
            await asyncio.sleep(LOOK_SECONDS)
            if request.arrived(0.0) is not None and not app.is_done:
                self.unfinished = app.current_buffer.text
                app.exit(result=ARRIVED)
                return


def _text(t: Any) -> str:
    from recall.lang import writeq
    return writeq(t)
