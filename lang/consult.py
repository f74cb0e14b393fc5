"""Loading source text into an engine: clauses, directives and frames.

A text is parsed whole before anything is added, so a syntax error anywhere
leaves the engine exactly as it was. Reconsulting a file replaces the
predicates it defined before.
"""
from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

from . import clause_cache
from .compile import Clause as Compiled
from .errors import Halt, InferenceLimitExceeded, PrologError, RecallError, SourceReadError, read_source
from .errors_text import describe
from .iso_errors import PrologThrow
from .memory import gc_paused, gc_resumed
from .parse_cache import cached_read, consult_key, save_codes
from .reader import Clause, FactRun, FrameText, ReadContext, fact_run, read_items
from .terms import Atom, Struct, deref, to_list

if TYPE_CHECKING:
    from .machine import Machine


class LoadError(RecallError):
    """A file that could not be read (missing, unreadable)."""


def _apply_op_directive() -> Any:
    """Parse-time hook: `:- op(P, T, N).` changes how the rest of the text reads."""
    def on_clause(clause: Clause, ctx: ReadContext) -> None:
        term = deref(clause.term)
        if type(term) is Struct and term.name == ":-" and len(term.args) == 1:
            goal = deref(term.args[0])
            if type(goal) is Struct and goal.name == "op" and len(goal.args) == 3:
                p, t, names = (deref(a) for a in goal.args)
                if type(p) is int and type(t) is Atom:
                    lst = to_list(names)
                    for n in (lst if lst is not None else [names]):
                        n = deref(n)
                        if type(n) is Atom:
                            try:
                                ctx.ops.add(p, t.name, n.name)
                            except ValueError:
                                pass
            if type(goal) is Struct and goal.name == "set_prolog_flag" and len(goal.args) == 2:
                flag, value = (deref(a) for a in goal.args)
                if type(flag) is Atom and type(value) is Atom:
                    ctx.flags[flag.name] = value.name
    return on_clause


def consult_text(engine: Machine, text: str, source: str = "user", library: bool = False) -> None:
    # Reading and compiling a big file makes millions of acyclic objects: the
    # cyclic collector is paused (lang.memory), and runs again for directives.
    with gc_paused() as paused:
        _consult_text(engine, text, source, library, paused)


def _consult_text(engine: Machine, text: str, source: str, library: bool, paused: bool) -> None:
    ops = engine.ops.copy()
    flags = dict(engine.flags)
    items = cached_read(read_items, text, source, ops, flags, _apply_op_directive())
    text_key = consult_key()
    # A FactRun stands for its clauses: `at` counts clauses as read_items gives them.
    kept = clause_cache.load(text_key, sum(len(i.terms) if type(i) is FactRun else 1 for i in items), source)
    fresh: list[Any] | None = [] if kept is None and text_key is not None else None
    # Parsed without error: from here on the text is loaded.
    engine.ops = ops
    engine.flags.update(flags)
    previous = engine.loaded_files.get(source, [])
    for key in previous:
        p = engine.preds.get(key)
        if p is not None and p.source == source:
            p.clear()
            p.source = None
    defined: list[tuple[str, int]] = []
    seen: set[tuple[str, int]] = set()
    index = at = 0
    while index < len(items):
        item = items[index]
        if type(item) is FactRun:
            if not _add_run(engine, (item.name, item.arity), item.terms, item.lines, source, library, seen,
                            defined):
                items[index:index + 1] = item.clauses()     # refused: clause by clause, each with its message
                continue
            n = len(item.terms)
        elif type(item) is Clause and item.ground:
            n = _fact_run(engine, items, index, source, library, seen, defined) - index
        else:
            n = 0
        if n:
            if fresh is not None:
                fresh.extend([clause_cache.GROUND] * n)
            index += 1 if type(item) is FactRun else n
            at += n
            continue
        index += 1
        at += 1
        if isinstance(item, FrameText):
            from .frames import frame_store
            frame_store(engine).load_text_frame(item, source)
            if fresh is not None:
                fresh.append(None)
            continue
        term = deref(item.term)
        if type(term) is Struct and term.name in (":-", "?-") and len(term.args) == 1:
            if fresh is not None:
                fresh.append(None)
            with gc_resumed(paused):
                _directive(engine, term.args[0], source, item.line)
            continue
        key = _clause_key(term)
        if key is None:
            raise _load_error(engine, source, item.line, f"not a valid clause head: {term!r}")
        _define(engine, key, source, item.line, library, seen, defined)
        compiled = kept[at - 1] if kept is not None else None
        try:
            if type(compiled) is tuple:
                ckey, head, body, nvars = compiled
                engine.add_compiled(ckey, Compiled(head, body, nvars, source, item.line), True, generate=True)
            else:
                ckey, clause = engine.add_clause(term, True, source, item.line, generate=True)
                if fresh is not None:
                    fresh.append(clause_cache.entry_of(term, ckey, clause))
        except PrologThrow as exc:
            if fresh is not None:
                fresh.append(None)
            engine.warn(f"ERROR: {source}:{item.line}:\nERROR:    {describe(exc.term)}")
        if library:
            engine.library_keys.add(key)
    engine.loaded_files[source] = defined
    if fresh is not None:
        clause_cache.keep(text_key, fresh)
    save_codes()


def _define(engine: Machine, key: tuple[str, int], source: str, line: int, library: bool,
            seen: set[tuple[str, int]], defined: list[tuple[str, int]]) -> None:
    """The first clause of `key` in this text: a definition elsewhere is replaced."""
    if key in seen:
        return
    seen.add(key)
    p = engine.preds.get(key)
    if not library and key in engine.library_keys:
        # A user definition replaces the library's, as in SWI-Prolog.
        engine.library_keys.discard(key)
        if p is not None:
            p.clear()
    elif p is not None and p.source not in (None, source) and not p.dynamic and not p.multifile:
        engine.warn(f"Warning: {source}:{line}:\nWarning:    Redefined {key[0]}/{key[1]} "
                    f"(was defined in {p.source})")
        p.clear()
    defined.append(key)


def _fact_run(engine: Machine, items: list, start: int, source: str, library: bool,
              seen: set[tuple[str, int]], defined: list[tuple[str, int]]) -> int:
    """Add the run of ground facts of one predicate that starts at items[start]
    (each read by the fast path, so known ground: it compiles to itself) in
    one pass, as the clause-by-clause loop would add them; return where the
    run ends -- `start` when it is not one (a directive, a predicate that
    cannot take clauses: the loop gives those their messages)."""
    key, end = fact_run(items, start)
    if key is None:
        return start
    run = items[start:end]
    if not _add_run(engine, key, [c.term for c in run], [c.line for c in run], source, library,
                    seen, defined):
        return start
    return end


def _add_run(engine: Machine, key: tuple[str, int], terms: list[Any], lines: list[int], source: str,
             library: bool, seen: set[tuple[str, int]], defined: list[tuple[str, int]]) -> bool:
    """Add ground facts of `key` (not a directive) as the loop would; False,
    and nothing added, when `key` cannot take clauses (a builtin)."""
    try:
        engine.pred(key)
    except PrologThrow:
        return False
    _define(engine, key, source, lines[0], library, seen, defined)
    engine.add_facts(key, [Compiled(term, (), 0, source, line) for term, line in zip(terms, lines)])
    if library:
        engine.library_keys.add(key)
    return True


def _clause_key(term: Any) -> tuple[str, int] | None:
    head = deref(term.args[0]) if type(term) is Struct and term.name == ":-" and len(term.args) == 2 else term
    if type(head) is Struct:
        return (head.name, len(head.args))
    if type(head) is Atom:
        return (head.name, 0)
    return None


def _load_error(engine: Machine, source: str, line: int, message: str) -> RecallError:
    return LoadError(f"{source}:{line}: {message}")


def _directive(engine: Machine, goal: Any, source: str, line: int) -> None:
    goal = deref(goal)
    if type(goal) is Struct and goal.name == "initialization":
        when = deref(goal.args[1]).name if len(goal.args) == 2 and type(deref(goal.args[1])) is Atom else "now"
        engine.initialization_goals.append((goal.args[0], source, line, when))
        return
    try:
        ok = engine.once(goal)
    except Halt:
        raise
    except (PrologError, PrologThrow) as exc:
        engine.warn(f"Warning: {source}:{line}:\nWarning:    Goal (directive) failed: "
                    f"{describe(exc.term)}")
        return
    except InferenceLimitExceeded as exc:
        engine.warn(f"Warning: {source}:{line}:\nWarning:    Goal (directive): {exc}")
        return
    if not ok:
        from .writer import writeq
        engine.warn(f"Warning: {source}:{line}:\nWarning:    Goal (directive) failed: user:{writeq(goal)}")


def consult_file(engine: Machine, path: str) -> str:
    """Consult a file; returns the path used. `foo` finds `foo.pl` or `foo.kb`."""
    resolved = resolve_path(path)
    try:
        text = read_source(resolved)
    except SourceReadError as exc:
        raise LoadError(str(exc)) from None
    consult_text(engine, text, resolved)
    return resolved


def resolve_path(path: str) -> str:
    if os.path.exists(path):
        return path
    for ext in (".pl", ".kb", ".pro"):
        if os.path.exists(path + ext):
            return path + ext
    raise LoadError(f"{path}: no such file")


def run_initialization(engine: Machine) -> list[tuple[Any, str, int, str]]:
    """The queued initialization/1 goals (to be run by the caller, in order)."""
    goals = engine.initialization_goals
    engine.initialization_goals = []
    return goals


def install(engine: Machine) -> None:
    def consult(e: Machine, a: tuple) -> bool:
        spec = deref(a[0])
        files = to_list(spec)
        for f in (files if files is not None else [spec]):
            f = deref(f)
            from .textutil import text_of
            name = text_of(f)
            try:
                consult_file(e, name)
            except LoadError as exc:
                raise PrologThrow(Struct("error", (Struct("existence_error", (Atom("source_sink"), f)),
                                                   Atom(str(exc))))) from None
            except RecallError as exc:
                e.warn(str(exc))
                return False
            for g, src, line, when in run_initialization(e):
                _directive(e, g, src, line)
        return True

    engine.det("consult", 1)(consult)
    engine.det("ensure_loaded", 1)(consult)
    engine.det("load_files", 2)(lambda e, a: consult(e, a[:1]))
    engine.det(".", 2)(lambda e, a: consult(e, (Struct(".", a),)))
