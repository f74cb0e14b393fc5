"""Driving the top level through prompt-toolkit's pipe input and a dummy output."""
from __future__ import annotations

import io
from dataclasses import dataclass
from typing import Any

from prompt_toolkit.history import InMemoryHistory
from prompt_toolkit.input import create_pipe_input
from prompt_toolkit.output import DummyOutput

from recall.lang import Engine
from recall.repl.toplevel import TopLevel

ENTER = "\r"
CTRL_D = "\x04"


@dataclass
class Session:
    out: str
    err: str
    rc: int
    top: TopLevel


def make_top(engine: Engine | None = None, inp: Any = None, **kwargs: Any) -> tuple[TopLevel, io.StringIO, io.StringIO]:
    out, err = io.StringIO(), io.StringIO()
    kwargs.setdefault("history", InMemoryHistory())
    kwargs.setdefault("banner", False)
    top = TopLevel(engine or Engine(), out=out, err=err, interactive=True, pt_input=inp,
                   pt_output=DummyOutput(), **kwargs)
    return top, out, err


def drive(keys: str, engine: Engine | None = None, setup: Any = None, **kwargs: Any) -> Session:
    """Type `keys` into an interactive top level, then end the input (Ctrl-D)."""
    with create_pipe_input() as inp:
        top, out, err = make_top(engine, inp, **kwargs)
        if setup is not None:
            setup(top)
        inp.send_text(keys)
        inp.close()
        rc = top.run()
    return Session(out.getvalue(), err.getvalue(), rc, top)


def script(text: str, engine: Engine | None = None, **kwargs: Any) -> Session:
    """Run `text` as piped (non-interactive) input."""
    out, err = io.StringIO(), io.StringIO()
    top = TopLevel(engine or Engine(), out=out, err=err, interactive=False, **kwargs)
    rc = top.run_script(io.StringIO(text))
    return Session(out.getvalue(), err.getvalue(), rc, top)
