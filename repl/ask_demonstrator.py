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
"""
from __future__ import annotations

import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from recall.kb.supervision import Demonstration, DemonstrationRequest
from recall.lang import Interrupted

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
        while True:
            try:
                line = session.prompt("recovery> ")
            except Interrupted:         # SIGTERM (the command line's handler): stops the command
                raise
            except (KeyboardInterrupt, EOFError):   # Ctrl-C typed at the prompt abandons the demonstration
                self.say("demonstration abandoned")
                return None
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


def _text(t: Any) -> str:
    from recall.lang import writeq
    return writeq(t)
