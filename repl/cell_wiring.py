"""Wiring the supervisor (kb) to the simulated cell (sim) for the commands
`recall supervise`, `recall campaign` and `recall demo`.

Everything a run needs is checked here before the run starts -- fault specs,
the store and output paths, the demonstration file -- so that bad input is
exit 2 with a clear message and the episode store is left as it was.
"""
from __future__ import annotations

import os
import re
import sys
from pathlib import Path
from typing import Any

from recall.lang import RecallError

OPERATOR_MODES = ("ask", "planner", "none", "scripted")
OPERATOR_HELP = ("who demonstrates a recovery when no episode fits: ask (type task operations; the "
                 "default on a terminal), planner (recall's complete planner plays the expert), none "
                 "(an unrecoverable failure stops the run, exit 4; the default elsewhere), scripted (the "
                 "shipped demonstrations, kb/demonstrations/), or FILE.kb (demonstration/5 facts)")


class UsageError(RecallError):
    """Bad arguments, found before anything runs."""


def store_location(arg: str | None) -> Any:
    """The episode store's location (--store, $RECALL_STORE, the per-user
    one), checked before anything is opened. A path: not empty, not a
    device, FIFO or socket, not the command's own stdout; an existing file
    must be a store, a new one must be creatable. A postgresql:// URL
    (kb.episodes.StoreURL, printed without its password): well formed, and
    psycopg installed (`recall[fleet]`); the server is asked when the store
    is opened."""
    from recall.kb.episodes import StoreError, not_a_store_file, require_psycopg, store_path
    try:
        p = store_path(arg)
    except StoreError as e:
        raise UsageError(str(e)) from None
    if not isinstance(p, Path):
        try:
            require_psycopg()
        except ImportError as e:
            raise UsageError(f"--store {p}: {e}") from None
        return p
    unusable = not_a_store_file(p)
    if unusable:
        raise UsageError(f"--store {p}: {unusable}")
    if p.is_dir():
        raise UsageError(f"--store {p}: is a directory")
    if p.exists():
        if not os.access(p, os.R_OK | os.W_OK):
            raise UsageError(f"--store {p}: permission denied")
        with open(p, "rb") as fh:
            head = fh.read(16)
        if head and not head.startswith(b"SQLite format 3"):
            raise UsageError(f"--store {p}: not an episode store (not an SQLite database)")
        return p
    parent = p.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise UsageError(f"--store {p}: cannot create it (directory {parent} is not writable)")
    return p


def product_runs(args: Any) -> list[str]:
    """The fault kinds of a run of many products (campaign, fleet), its
    numbers and its plot path checked first."""
    from recall.kb.supervision import parse_kinds

    from .output_paths import writable
    if args.products < 1:
        raise UsageError("--products must be at least 1")
    if args.faults_per_product < 1:
        raise UsageError(f"--faults-per-product must be at least 1, not {args.faults_per_product}")
    kinds = parse_kinds(args.faults)
    if args.plot:
        writable(args.plot, "--plot", (".png",))
    return kinds


class CellWiring:
    """The supervisor's engine, the cell layout from kb data, and cells."""

    def __init__(self, kb_files: list[str] | None = None) -> None:
        from recall.kb import layout_facts
        from recall.kb.episodes import episode_engine
        from recall.kb.supervision import supervisor_engine
        from recall.sim.layout import CellLayout, LayoutError

        try:
            self.engine = supervisor_engine(episode_engine(list(kb_files or [])))
        except OSError as e:
            raise UsageError(str(e)) from None
        try:
            self.layout = CellLayout.from_facts(layout_facts(self.engine))
        except LayoutError as e:
            raise UsageError(f"cell layout: {e}") from None

    def problem(self, name: str | None) -> str:
        """The problem to run: `name`, checked, or the kb's default one."""
        from recall.kb.planning import PlanningError, default_problem, known_problems, problem_names
        if name is None:
            try:
                return default_problem(self.engine)
            except PlanningError as e:
                raise UsageError(str(e)) from None
        known = problem_names(self.engine)
        if name not in known:
            raise UsageError(f"no product {name!r} to assemble (known problems: {known_problems(known)})")
        return name

    def faults(self, specs: list[str], problem: str, objects: set[str] | None = None) -> list[Any]:
        """Parsed and validated fault specs (UsageError names the bad one);
        `objects` are more object names a defective fault may name (those a
        given plan creates)."""
        from recall.sim.faults import FaultSpecError, check_product, parse_faults, validate
        try:
            faults = parse_faults(specs)
        except FaultSpecError as e:
            raise UsageError(str(e)) from None
        L = self.layout
        if problem not in L.products:
            raise UsageError(f"no product {problem!r} in the cell layout (known: {', '.join(sorted(L.products))})")
        from recall.kb.planning import FRESH_PREFIX
        known = {slot.name for pal in L.pallets.values() for slot in pal.slots} | (objects or set())
        known |= {f.target for f in faults if f.kind == "defective" and
                  re.fullmatch(rf"{FRESH_PREFIX}\d+", f.target)}
        try:
            validate(faults, L.tools, L.feeders, L.table, known, set(L.products[problem]))
            check_product(faults, L, problem)
        except FaultSpecError as e:
            raise UsageError(str(e)) from None
        return faults

    def cell(self, faults: list[Any], seed: int, frames: bool = False) -> Any:
        from recall.sim.cell import Cell
        return Cell(self.layout, faults, seed=seed, frame_every=0.25 if frames else None)


def demonstrator_for(mode: str | None, interactive: bool, budget: int = 20_000) -> Any:
    """The operator of a --operator value (UsageError for a bad one)."""
    from recall.kb.episodes import DemonstrationBook, DemonstrationFileError, shipped_files
    from recall.kb.supervision import NoDemonstrator, PlannerDemonstrator, ScriptedDemonstrator

    mode = mode or ("ask" if interactive else "none")
    if mode == "ask":
        from .ask_demonstrator import AskDemonstrator
        return AskDemonstrator()
    if mode == "planner":
        return PlannerDemonstrator(budget)
    if mode == "none":
        return NoDemonstrator()
    paths = shipped_files() if mode == "scripted" else [Path(mode)]
    if mode != "scripted" and not Path(mode).is_file():
        raise UsageError(f"--operator {mode}: not a mode ({', '.join(OPERATOR_MODES)}) nor a demonstration file")
    try:
        return ScriptedDemonstrator(DemonstrationBook(paths))
    except (DemonstrationFileError, RecallError) as e:
        raise UsageError(f"--operator {mode}: {e}") from None


def plan_names(ops: list[str]) -> set[str]:
    """The names a plan's text mentions (quoted ones unquoted): the objects it creates among them."""
    return {t.strip("'") for op in ops for t in re.findall(r"'[^']*'|[a-z][A-Za-z0-9_#]*", op)}


def fired(cell: Any, task_index: int) -> list[str]:
    """The injected faults that acted during a task operation (the cell's ground truth)."""
    return [spec for i, spec in getattr(cell, "fault_log", []) if i == task_index]


def score_truth(cell: Any, result: Any) -> None:
    """Give each failure record the faults that caused it, for scoring only."""
    for f in result.failures:
        f.truth = fired(cell, f.task_index)


def unstored(failures: list[Any]) -> list[str]:
    """Why each recovery that was to be learned was not stored (the store refused it)."""
    return [f.store_error for f in failures if getattr(f, "store_error", None)]


def warn_unstored(label: str, errors: list[str]) -> None:
    """Nothing learned is dropped silently: one warning on stderr per episode lost."""
    for error in errors:
        print(f"{label}: warning: a learned episode could not be stored: {error}", file=sys.stderr)


def remote_cell(args: Any) -> Any:
    """The remote cell of --cell, connected and brought to a fresh start
    (None without --cell). Everything wrong before the run -- a malformed
    URL, nothing answering, a server that is not a recall cell, asyncua
    missing, --fault given to the client -- is a UsageError (exit 2)."""
    url = getattr(args, "cell", None)
    if not url:
        return None
    from recall.sim.opcua.errors import CellLost, CellUnavailable, require_asyncua
    if getattr(args, "fault", None):
        raise UsageError("--fault with --cell: the faults are the cell's secret; give them to "
                         "`recall cell serve --fault ...`")
    render = getattr(args, "render", None)
    if render and render.lower().endswith(".gif"):
        raise UsageError("--render FILE.gif needs the in-process cell's frames; with --cell, render a .png")
    security = None
    files = (args.cell_certificate, args.cell_private_key, args.cell_server_certificate)
    if any(files) and not all(files):
        raise UsageError("--cell-certificate, --cell-private-key and --cell-server-certificate go together")
    from recall.sim.opcua.auth import CredentialError, client_password, split_user  # (no asyncua needed)
    try:
        require_asyncua()
        from recall.sim.opcua.client import ClientSecurity, OpcUaCell, check_url
        check_url(url)
        user, _ = split_user(url)
        password_file = getattr(args, "cell_password_file", None)
        if password_file and user is None:
            raise UsageError(f"--cell-password-file with --cell {url}: the URL names no user "
                             f"(opc.tcp://USER@HOST:PORT)")
        password = client_password(password_file) if user is not None else None
        if all(files):
            security = ClientSecurity(*(Path(f) for f in files))
        cell = OpcUaCell(url, args.cell_timeout, security, password)
    except (CellUnavailable, CredentialError) as e:
        raise UsageError(str(e)) from None
    except CellLost as e:
        raise UsageError(e.message()) from None
    try:
        return cell.home()
    except CellLost as e:
        cell.close()
        raise UsageError(e.message()) from None


def close_cell(cell: Any) -> None:
    """Close a remote cell's link (an in-process cell has none)."""
    close = getattr(cell, "close", None)
    if close is not None:
        close()


def cell_lost(label: str, lost: Any, store: bool = True) -> int:
    """Say that the remote cell was lost, and what that left; its exit code."""
    from .exitcodes import CELL_LOST
    left = " (the episode store holds only the episodes learned complete before it)" if store else ""
    print(f"{label}: {lost.message()}; the run was stopped there{left}", file=sys.stderr)
    return CELL_LOST
