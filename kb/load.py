"""The one way to load the knowledge into an engine.

Every command, the top level and the services load through `load_engine`:
the shipped kb (the cell's files in load order, then every product file in
kb/products/ -- a product and its problems are data, docs/new_product.md),
then named knowledge files of kb/ (the diagnoses and features, the
monitoring expectations), then the user's files. Whenever the shipped kb is
loaded the product check runs (kb.product_check), so `recall repl`, `query`
and `plan` see the same checked kb.

A situation file is not consulted: it is data (load_situation), parsed and
checked to hold situation facts only (kb.sources.SITUATION_FACTS:
failure_situation/4, plan_before_failure/3, recovery_demonstration/2,
failure_observation/3). A directive, a rule or any other clause is refused
with its file:line and nothing of the file is ever called, so `:- halt(3).`
or a looping directive is an error, not an exit status or a hang.
"""
from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from typing import Any

from recall.kb.sources import (  # noqa: F401  (re-exported)
    DATA_FACTS,
    ENVELOPE_FACTS,
    KB_DIR,
    MODEL_FACTS,
    MODEL_FRAME_SLOTS,
    SITUATION_FACTS,
    kb_digest,
)
from recall.lang import Engine, RecallError

DEFAULT_KB = (
    "vocabulary.kb",    # fluent/1 and static/1 (declares the fluents: load first)
    "taxonomy.kb",      # entity classes (frames)
    "cell.kb",          # the cell's resources and static facts
    "cell_layout.kb",   # poses and shapes for the simulator
    "expansions.kb",    # task operation -> elementary operations
    "operators.kb",     # the 14 task-level operators, fluent/1, static/1
    "op_taxonomy.kb",   # Fig. 6
    "operation_frames.kb",  # task operations and beliefs as frames, their demon
    "failure_taxonomy.kb",  # the diagnoses as a hierarchy of failure classes (frames)
    "planning.kb",      # cost_estimate/3, equivalent_states/2
    "problems.kb",      # initial_state/2, goal_state/2
    "product_checks.kb",  # product_problem/2: what makes a product unusable (kb.product_check)
)
PRODUCTS_DIR = KB_DIR / "products"    # one .kb file per product and its problems


def default_kb_files() -> list[str]:
    """The shipped kb, absolute paths, in load order: the cell, then the products."""
    return [str(KB_DIR / name) for name in DEFAULT_KB] + sorted(str(p) for p in PRODUCTS_DIR.glob("*.kb"))


def load_engine(files: Iterable[str] = (), *, shipped: bool = True, knowledge: Sequence[str] = (),
                base: Sequence[str] | None = None, inference_limit: int | None = None,
                prepare: Callable[[Engine], None] | None = None, shipped_model: bool = False) -> Engine:
    """An engine with the shipped kb (unless `shipped` is false, or `base`
    names other files to load in its place), the `knowledge` files of kb/,
    then `files`. `prepare(engine)` runs before the first file is consulted
    (builtins a caller adds); `shipped_model`: then the shipped diagnosis
    model, as data (add_shipped_model). Raises a RecallError on the first
    bad file, and ProductError when the shipped kb holds a product the cell
    cannot make.

    The shipped kb alone (no `files`, no `base`) is restored from its
    snapshot when one was kept (lang.snapshot; keyed by kb.snapshot_key),
    and kept after it is consulted."""
    files = list(files)
    first = list(base) if base is not None else (default_kb_files() if shipped else [])
    consulted = first + [str(KB_DIR / name) for name in knowledge] + files
    kept = snapshot_key(consulted, prepare, shipped_model) if shipped and base is None and not files else None
    engine = _restored(kept, prepare) if kept is not None else None
    if engine is None:
        engine = Engine()
        if shipped or base is not None or knowledge:
            install(engine)         # declare_fluent/1, which the kb's files call
        if prepare is not None:
            prepare(engine)
        for path in consulted:
            engine.consult_file(path)
        if shipped or base is not None:
            from recall.kb.product_check import check as check_products
            check_products(engine)
        if shipped_model:
            add_shipped_model(engine)
        if kept is not None:
            from recall.lang import snapshot
            snapshot.save(engine, _bare(prepare), *kept)
    if inference_limit is not None:
        engine.inference_limit = inference_limit
    return engine


def _bare(prepare: Callable[[Engine], None] | None) -> Engine:
    """An engine as load_engine makes it before the first file, without the
    library (a snapshot holds it too)."""
    from recall.lang import consult
    engine = Engine(load_library=False)
    consult.install(engine)
    install(engine)
    if prepare is not None:
        prepare(engine)
    return engine


def _restored(kept: tuple[str, str], prepare: Callable[[Engine], None] | None) -> Engine | None:
    from recall.lang import snapshot
    engine = _bare(prepare)
    return engine if snapshot.restore(engine, *kept) else None


def snapshot_key(paths: list[str], prepare: Callable[[Engine], None] | None,
                 shipped_model: bool) -> tuple[str, str] | None:
    """(the name of the snapshot of these files, its key): the name from the
    files' paths, `prepare` and `shipped_model`; the key from the content of
    each file and from recall's code that reads them (lang/, this module,
    kb.sources, kb.product_check, the module of `prepare`), by size and
    time (snapshot.file_digest). None when the
    cache is off or `prepare` is not a module's function (a closure cannot
    be told from another)."""
    import sys

    from recall.lang import snapshot
    from recall.lang.cache_dir import location
    if location() is None:
        return None
    code = snapshot.code_files(snapshot.LANG_DIR) + [str(KB_DIR / n) for n in ("load.py", "sources.py",
                                                                                "product_check.py")]
    ident = "-"
    if prepare is not None:
        module = sys.modules.get(getattr(prepare, "__module__", ""), None)
        where = getattr(module, "__file__", None)
        if where is None or "<" in getattr(prepare, "__qualname__", "<"):
            return None
        ident = f"{prepare.__module__}.{prepare.__qualname__}"
        code.append(where)
    model = KB_DIR / "diagnosis_model.kb"
    data = [str(model)] if shipped_model and model.exists() else []
    config = "\0".join(paths + [ident, str(shipped_model), sys.implementation.cache_tag or ""]).encode()
    try:
        key = snapshot.file_digest(paths + data, config, code=code)
    except OSError:
        return None
    from recall.lang.digest import content_hash
    return content_hash(config).hexdigest()[:16], key


def install(engine) -> None:
    """Builtins the kb files need, for an engine that lacks them:
    declare_fluent(Name/Arity) (or a list of them) -- calls to Name/Arity are
    answered from engine.state. Call before consulting default_kb_files()."""
    from recall.lang.terms import Atom, Struct, deref, to_list

    if ("declare_fluent", 1) in engine.table:
        return

    @engine.det("declare_fluent", 1)
    def _declare(e, a):
        t = deref(a[0])
        items = to_list(t)
        for spec in (items if items is not None else [t]):
            spec = deref(spec)
            if not (type(spec) is Struct and spec.name == "/" and len(spec.args) == 2):
                from recall.lang.iso_errors import type_error
                raise type_error("predicate_indicator", spec)
            name, arity = deref(spec.args[0]), deref(spec.args[1])
            if type(name) is not Atom or not isinstance(arity, int):
                from recall.lang.iso_errors import type_error
                raise type_error("predicate_indicator", spec)
            e.declare_fluent(name.name, arity)
        return True


class DataFileError(RecallError):
    """A data file (a situation, a diagnosis model, an envelope) that cannot be
    read, or holds something other than the facts of its kind."""


class SituationFileError(DataFileError):
    """A situation file that cannot be read, or holds something other than situation facts."""


def _names(facts: frozenset[tuple[str, int]]) -> str:
    return ", ".join(f"{n}/{a}" for n, a in sorted(facts))


def read_data_file(path: str, facts: frozenset[tuple[str, int]], kind: str, *,
                   frame_slots: frozenset[str] = frozenset(),
                   error: type[RecallError] = DataFileError) -> tuple[str, list[Any]]:
    """The path used (`foo` finds `foo.kb`, as consult does) and the items of
    the data file at `path`, parsed and never run: (fact, line) for each fact
    of one of `facts`, and each frame (a reader FrameText) when `frame_slots`
    names the slots a frame of this kind may have (a demon is code: refused).
    `error` names the first item that is anything else, with its file:line:
    a directive, a rule, a fact of another predicate."""
    from recall.lang.consult import resolve_path
    from recall.lang.errors import read_source
    from recall.lang.operators import STANDARD
    from recall.lang.parse_cache import cached_read
    from recall.lang.reader import Clause, FrameText, read_items
    from recall.lang.terms import Atom, Struct, deref

    resolved = resolve_path(path)
    text = read_source(resolved, kind)
    try:
        # The parse goes through the (authenticated) parse cache; no directive
        # of the text changes how it reads (on_clause None: nothing is applied).
        items = cached_read(read_items, text, resolved, STANDARD.copy(), {}, None, consulting=False)
    except RecallError as exc:
        raise error(str(exc)) from None
    names = _names(facts)
    out: list[Any] = []
    for item in items:
        where = f"{resolved}:{item.line}"
        if isinstance(item, FrameText):
            bad = next((deref(k) for k, _, _ in item.slots
                        if type(deref(k)) is not Atom or deref(k).name not in frame_slots), None)
            if not frame_slots:
                raise error(f"{where}: a frame is not allowed in a {kind} (only facts of {names}; "
                            "it is read as data, never run)")
            if bad is not None:
                from recall.lang.writer import writeq
                raise error(f"{where}: slot {writeq(bad)} of frame {item.name} is not allowed in a {kind} "
                            f"(only {', '.join(sorted(frame_slots))}; it is read as data, never run)")
            out.append(item)
            continue
        t = deref(item.term) if isinstance(item, Clause) else None
        if type(t) is Struct and t.name in (":-", "?-") and len(t.args) == 1:
            raise error(f"{where}: a directive is not allowed in a {kind} (it is read as data, never run)")
        if type(t) is Struct and t.name == ":-" and len(t.args) == 2:
            raise error(f"{where}: a rule is not allowed in a {kind} "
                        f"(only facts of {names}; it is read as data, never run)")
        key = (t.name, len(t.args)) if type(t) is Struct else (t.name, 0) if type(t) is Atom else None
        if key not in facts:
            raise error(f"{where}: only facts of {names} may stand in a {kind} (it is read as data, never run)")
        out.append((t, item.line))
    return resolved, out


def load_data_file(engine: Any, path: str, facts: frozenset[tuple[str, int]], kind: str, *,
                   frame_slots: frozenset[str] = frozenset(),
                   error: type[RecallError] = DataFileError) -> str:
    """Add the facts (and frames) of the data file at `path` to `engine`, as
    consulting a file of facts would (recorded in engine.loaded_files), without
    running anything (read_data_file); returns the path used. Nothing is added
    unless the whole file reads."""
    from recall.lang.iso_errors import PrologThrow

    resolved, items = read_data_file(path, facts, kind, frame_slots=frame_slots, error=error)
    defined: list[tuple[str, int]] = []
    for item in items:
        if not isinstance(item, tuple):
            from recall.lang.frames import frame_store
            frame_store(engine).load_text_frame(item, resolved)
            continue
        term, line = item
        key = (term.name, len(term.args)) if hasattr(term, "args") else (term.name, 0)
        if key not in defined:
            defined.append(key)
        try:
            engine.add_clause(term, True, resolved, line)
        except (RecallError, PrologThrow) as exc:
            raise error(f"{resolved}:{line}: {exc}") from None
    engine.loaded_files[resolved] = defined
    return resolved


def read_situation_file(path: str) -> tuple[str, list[tuple[Any, int]]]:
    """The path used (`foo` finds `foo.kb`, as consult does) and the facts of
    the file with their lines; SituationFileError names the first thing that
    is not a situation fact."""
    return read_data_file(path, SITUATION_FACTS, "situation file", error=SituationFileError)


def load_situation(engine: Any, path: str) -> str:
    """Add the facts of the situation file at `path` to `engine` (as consulting
    a file of facts would, recorded in engine.loaded_files), without running
    anything; returns the path used."""
    return load_data_file(engine, path, SITUATION_FACTS, "situation file", error=SituationFileError)


def add_shipped_model(engine: Any) -> None:
    """The shipped diagnosis model's facts and node frames, read as data
    (load_data_file: nothing of it runs), into an engine that has none of
    its own: the top level and `recall query` show them as the README says
    (`listing(diagnosis_rule)`, `show_frame(dnode_0)`)."""
    from recall.lang.frames import frame_store
    path = KB_DIR / "diagnosis_model.kb"
    if not path.exists() or any(key in engine.preds for key in MODEL_FACTS) \
            or "dnode_0" in frame_store(engine).frames:
        return
    load_data_file(engine, str(path), MODEL_FACTS, "diagnosis model file", frame_slots=MODEL_FRAME_SLOTS)
