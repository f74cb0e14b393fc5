"""Top-level commands, registered on the engine as predicates.

A *command provider* is a function `provider(engine, toplevel)` that
registers predicates (`engine.det(name, arity)(fn)`, `fn(engine, args) ->
bool`) and may add lines to the `help.` text with `toplevel.add_help(...)`.
The top level calls every provider in `COMMAND_PROVIDERS` at start-up, in
order. Entries are "module:function" names, imported when the REPL starts;
a module that does not exist (yet) is skipped, so later issues can list
theirs here before they land:

    COMMAND_PROVIDERS.append("recall.repl.kb_predicates:install")   # plan/1, recover/1, ...

`register_provider()` adds one at run time (a callable or a name).
"""
from __future__ import annotations

import importlib
import io
from collections.abc import Callable
from typing import Any

from recall.lang.compile import _Frame, decompile
from recall.lang.dispatch import K_DET, K_FLUENT, K_USER
from recall.lang.iso_errors import existence_error, type_error
from recall.lang.terms import Atom, Struct, deref

from .answers import portray_clause, term_text

COMMAND_PROVIDERS: list[Any] = [
    "recall.repl.commands:install_core",
    "recall.repl.commands:install_rich_show_frame",
    # Later issues: plan/1, show_episode/1, recover/1 -- add their providers here.
    "recall.repl.kb_predicates:install",
]


def register_provider(provider: str | Callable[[Any, Any], None]) -> None:
    if provider not in COMMAND_PROVIDERS:
        COMMAND_PROVIDERS.append(provider)


def install_providers(engine: Any, toplevel: Any, providers: list[Any] | None = None) -> list[str]:
    """Run the providers; returns the warnings (a provider that failed)."""
    warnings = []
    for spec in COMMAND_PROVIDERS if providers is None else providers:
        fn = spec
        if isinstance(spec, str):
            module_name, _, attr = spec.partition(":")
            try:
                module = importlib.import_module(module_name)
            except ModuleNotFoundError as exc:
                if exc.name and (module_name == exc.name or module_name.startswith(exc.name + ".")):
                    continue        # not there (yet): skip quietly
                warnings.append(f"Warning: command provider {spec}: {exc}")
                continue
            except Exception as exc:      # a broken provider must not stop the REPL
                warnings.append(f"Warning: command provider {spec}: {type(exc).__name__}: {exc}")
                continue
            fn = getattr(module, attr or "install", None)
            if fn is None:
                warnings.append(f"Warning: command provider {spec}: no function {attr or 'install'}")
                continue
        try:
            fn(engine, toplevel)
        except Exception as exc:
            warnings.append(f"Warning: command provider {spec}: {type(exc).__name__}: {exc}")
    return warnings


# ---------------------------------------------------------------------------
# help/0, listing/0,1, portray_clause/1

HELP = """\
recall top level -- queries are Prolog goals ending in a full stop:
    ?- member(X, [a, b]).
After an answer: ; or space for the next one, Enter or . to stop.
Ctrl-C stops a running query; Ctrl-D (or halt.) leaves. Tab completes
predicate, frame and slot names; history is kept between sessions.

Commands:
    help.                    this text
    halt.                    leave
    consult(File).  [File].  load a .kb/.pl file (a file with an error loads nothing)
    listing(Name).           the clauses of Name or Name/Arity (listing. for all yours)
    portray_clause(Term).    print a clause as listing/1 does
    show_frame(Frame).       a frame in the Fig. 2 form
    get_value(Frame, Slot, Value).   a slot value, inherited (get_local_value/3: local only)
"""


def _out(e: Any) -> Any:
    return e.out


def _listing_keys(e: Any, spec: Any) -> list[tuple[str, int]]:
    spec = deref(spec)
    if type(spec) is Atom:
        name, arity = spec.name, None
    elif (type(spec) is Struct and spec.name == "/" and len(spec.args) == 2
          and type(deref(spec.args[0])) is Atom and type(deref(spec.args[1])) in (int, type(None))):
        name, arity = deref(spec.args[0]).name, deref(spec.args[1])
    elif type(spec) is Struct and spec.name == "/" and len(spec.args) == 2 and type(deref(spec.args[0])) is Atom:
        name, arity = deref(spec.args[0]).name, None   # Name/_
    else:
        raise type_error("predicate_indicator", spec)
    keys = {k for k in list(e.preds) + list(e.table) if k[0] == name and (arity is None or k[1] == arity)}
    return sorted((k for k in keys if not _empty_user_pred(e, k)), key=lambda k: k[1])


def _empty_user_pred(e: Any, key: tuple[str, int]) -> bool:
    entry = e.table.get(key)
    p = e.preds.get(key)
    return (entry is None or entry[0] == K_USER) and (p is None or (not p.clauses and not p.dynamic))


def listing_text(e: Any, key: tuple[str, int]) -> str:
    indicator = term_text(Struct("/", (Atom(key[0]), key[1])), e.ops)
    entry = e.table.get(key)
    p = e.preds.get(key)
    if entry is not None and entry[0] == K_FLUENT:
        return f"%   Fluent: {indicator} (answered from the current state)\n\n"
    if p is None or (entry is not None and entry[0] != K_USER):
        return f"%   Foreign: {indicator}\n\n"
    out = []
    if p.dynamic:
        out.append(f":- dynamic {indicator}.\n\n")
    for clause in p.clauses:
        if clause.erased:
            continue
        frame = _Frame()
        head = decompile(clause.head, frame)
        body = _body(clause, frame)
        out.append(portray_clause(Struct(":-", (head, body)), e.ops))
    out.append("\n")
    return "".join(out)


def _body(clause: Any, frame: Any) -> Any:
    from recall.lang.builtins import body_term
    return body_term(clause, frame)


def install_core(e: Any, toplevel: Any) -> None:
    @e.det("help", 0)
    def _help(e: Any, a: tuple) -> bool:
        text = HELP
        extra = getattr(toplevel, "help_lines", [])
        if extra:
            text += "".join(f"    {line}\n" for line in extra)
        _out(e).write(text)
        return True

    @e.det("listing", 1)
    def _listing(e: Any, a: tuple) -> bool:
        spec = deref(a[0])
        keys = _listing_keys(e, spec)
        if not keys:
            raise existence_error("procedure", spec)
        for key in keys:
            _out(e).write(listing_text(e, key))
        return True

    @e.det("listing", 0)
    def _listing_all(e: Any, a: tuple) -> bool:
        library = getattr(e, "library_keys", set())
        for key, p in list(e.preds.items()):
            if key in library or key[0].startswith("$"):
                continue
            if not p.clauses and not p.dynamic:
                continue
            _out(e).write(listing_text(e, key))
        return True

    @e.det("portray_clause", 1)
    def _portray(e: Any, a: tuple) -> bool:
        _out(e).write(portray_clause(a[0], e.ops))
        return True


# ---------------------------------------------------------------------------
# show_frame/1,2 rendered with rich on a terminal

def install_rich_show_frame(e: Any, toplevel: Any) -> None:
    """Wrap lang's show_frame/1,2: on a terminal, render the same text in a
    rich panel; otherwise (piped, tests) leave the text exactly as lang writes it."""
    for arity in (1, 2):
        entry = e.table.get(("show_frame", arity))
        if entry is None or entry[0] != K_DET or getattr(entry[1], "_recall_rich", False):
            continue
        original = entry[1]

        def wrapper(e: Any, a: tuple, original: Any = original) -> bool:
            # Rich only when the text goes to the terminal itself (not with_output_to/2 etc.).
            if not getattr(toplevel, "rich_output", False) or e.out is not toplevel.out:
                return original(e, a)
            buf = io.StringIO()
            old = e.out
            e.out = buf
            try:
                ok = original(e, a)
            finally:
                e.out = old
            render_frame_text(buf.getvalue(), toplevel)
            return ok

        wrapper._recall_rich = True  # type: ignore[attr-defined]
        e.table[("show_frame", arity)] = (K_DET, wrapper)


def render_frame_text(text: str, toplevel: Any) -> None:
    from rich.console import Console
    from rich.panel import Panel
    from rich.syntax import Syntax

    body = text.rstrip("\n")
    first = body.splitlines()[0] if body else ""
    title = first[len("Frame:"):].split("{")[0].strip() if first.startswith("Frame:") else None
    console = Console(file=toplevel.out, highlight=False, soft_wrap=False)
    syntax = Syntax(body, "prolog", theme="ansi_dark", background_color="default", word_wrap=True)
    console.print(Panel(syntax, title=title, title_align="left", expand=False, border_style="cyan"))
