"""The memory budget: SWI-Prolog's `stack_limit` for a Python process.

Terms here are Python objects, not cells on Prolog stacks, so the budget is
on what the process holds: its resident set size. It is process-wide (RSS
is), shared by every engine in the process. The checks are cheap and spread
where memory is taken:

- the engine reads RSS every `POLL_INFERENCES` inferences (folded into its
  inference-limit test, so the hot loop pays nothing);
- the reader every `POLL_CLAUSES` clauses, for huge files;
- a search (the planner's, the recovery's) every `POLL_EXPANSIONS` nodes;
- a builtin that is about to allocate a known amount at once (a list of N
  cells, a long atom, a huge integer) asks `reserve(nbytes)` first.

The engine's poll also pauses Python's cyclic collector for the rest of a
long query (see "the cyclic collector during a query" below).

Going over raises `MemoryError`, which the engine turns into the catchable
`resource_error(memory)`, exactly as it does a `MemoryError` from Python
itself (what `recall run` and `recall query` make sure of with an address
space limit a little above the budget).
"""
from __future__ import annotations

import gc
import os
import re
from collections.abc import Iterator
from contextlib import contextmanager

POLL_INFERENCES = 4096
POLL_CLAUSES = 512
POLL_EXPANSIONS = 1024   # a search (kb.planning.search) reads RSS every this many expanded nodes
CELL_BYTES = 72          # a Var or a list cell with its argument tuple, roughly
_PAGE = os.sysconf("SC_PAGE_SIZE") if hasattr(os, "sysconf") else 4096
_GIB = 1 << 30


def physical_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return 8 * _GIB


def default_limit() -> int:
    """The budget of a command that runs a program (`recall run`, `query`,
    the top level): a quarter of the machine, at most 1.5 GiB -- room for any
    ordinary program, and a runaway stops well before it troubles the machine."""
    return min(3 * _GIB // 2, physical_memory() // 4)


def library_limit() -> int:
    """The budget of an engine in a process that set none (a library user,
    the test suite): half the machine, a last guard only."""
    return physical_memory() // 2


_limit = library_limit()
_statm: int | None = None
_polls = 0


def memory_limit() -> int:
    """The budget in bytes (0: none)."""
    return _limit


def set_memory_limit(nbytes: int) -> None:
    global _limit
    if nbytes < 0:
        raise ValueError("a memory limit cannot be negative")
    _limit = nbytes


def rss() -> int:
    """Resident set size of this process in bytes (0 where it cannot be read)."""
    global _statm
    try:
        if _statm is None:
            _statm = os.open("/proc/self/statm", os.O_RDONLY)
        return int(os.pread(_statm, 64, 0).split()[1]) * _PAGE
    except (OSError, IndexError, ValueError):
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def check_memory(extra: int = 0) -> None:
    """Raise MemoryError when RSS (plus `extra` bytes about to be taken) is over the budget."""
    if _limit and rss() + extra > _limit:
        raise MemoryError(budget_message())


def reserve(nbytes: int) -> None:
    """Before allocating about `nbytes` at once: over the budget, MemoryError now
    (cheap for small requests, which never read RSS)."""
    if _limit and nbytes > (1 << 20):
        check_memory(nbytes)


def reserve_bits(nbits: int) -> None:
    """Before computing an integer of about `nbits` bits (a power, a shift)."""
    if nbits > (1 << 23):
        reserve(nbits >> 3)


def reserve_cells(n: int) -> None:
    """Before building n list cells or variables."""
    reserve(n * CELL_BYTES)


def poll_memory() -> None:
    """Called per clause read: RSS is read every POLL_CLAUSES calls."""
    global _polls
    _polls += 1
    if _polls >= POLL_CLAUSES:
        _polls = 0
        check_memory()


# -- the cyclic collector during a query ---------------------------------------
#
# Terms are trees: a query makes next to no cyclic garbage (a collection
# after 20,000 rounds each of catch/throw, findall, assert/retract or \+
# found 5 objects, after naive reverse none), so reference counting leaves
# the collector next to nothing, and its young collections only walk the
# terms a long query keeps -- each once, 15 % of naive reverse. So while
# queries run the young generation is large (QUERY_THRESHOLDS), and the
# engine's first memory poll in a query (after POLL_INFERENCES inferences:
# a short query pays nothing) pauses the collector. The query whose poll
# paused it turns it back on when it hands an answer to its caller (whose
# code is not the query's) and when it ends, however it ends; a query a
# builtin runs inside it leaves it paused (paused_here). While it is
# paused, the poll collects when the process has grown by
# QUERY_COLLECT_STEP since the pause or the last collection (a builtin's
# Python code can make cycles), and before it reports the budget exceeded.

QUERY_COLLECT_STEP = 256 << 20
QUERY_THRESHOLDS = (200_000, 50, 50)   # the collector's, while queries run and before a pause
query_paused = False     # the collector is off because a query's poll turned it off
paused_depth = 0         # how many queries were open when it did: the one that turns it back on
_collect_at = 0          # RSS past which the poll collects
_queries = 0             # queries begun and not ended (they nest, and may be held open by callers)
_thresholds_before: tuple[int, int, int] = (700, 10, 10)
_lent = 0                # queries whose callers hold an answer
_lent_from: tuple[int, int, int] = (700, 10, 10)   # the thresholds before the first of them


def enter_query() -> None:
    """A query begins: the collector's young generation at QUERY_THRESHOLDS
    (a short query, which never polls, makes a few thousand objects: none
    walked), until the last query open ends (leave_query)."""
    global _queries, _thresholds_before
    if not _queries:
        _thresholds_before = gc.get_threshold()
        gc.set_threshold(*QUERY_THRESHOLDS)
    _queries += 1


def leave_query() -> None:
    """A query ends, however it ends: the collector back on if its poll
    paused it (paused_here), the thresholds back if it was the last open."""
    global _queries
    if paused_here():
        resume_after_query()
    _queries -= 1
    if not _queries:
        gc.set_threshold(*_thresholds_before)


def paused_here() -> bool:
    """Whether the collector is off by the poll of the innermost open query
    (a query a builtin of it runs leaves it off when it ends or answers:
    the builtin's code is the paused query's)."""
    return query_paused and paused_depth == _queries


def resume_after_query() -> None:
    """The collector back on, where a query's poll paused it."""
    global query_paused
    query_paused = False
    gc.enable()


def lend_collector() -> bool:
    """Before a query hands an answer to its caller, if its poll paused the
    collector (paused_here; else False, nothing done): the collector on,
    with the young generation's threshold moved past what the query made, so
    that the caller's first allocation does not walk the query's live terms
    (they die when its bindings are undone). The thresholds come back when
    the last query that lent them takes them back (take_back_collector):
    queries nest, and may run in threads."""
    global _lent, _lent_from
    if not paused_here():
        return False
    if not _lent:
        _lent_from = gc.get_threshold()
    _lent += 1
    young, middle, old = _lent_from
    gc.set_threshold(gc.get_count()[0] + young, middle, old)
    resume_after_query()
    return True


def take_back_collector() -> None:
    global _lent
    _lent -= 1
    if not _lent:
        gc.set_threshold(*_lent_from)


def poll_query_memory() -> None:
    """The engine's poll, every POLL_INFERENCES inferences: the budget, and
    the collector (paused at the first poll, collecting past the mark)."""
    global query_paused, paused_depth, _collect_at
    used = rss()
    if query_paused:
        if used > _collect_at:
            gc.collect(0)
            used = rss()
            _collect_at = used + QUERY_COLLECT_STEP
    elif gc.isenabled():          # (when off already -- a search's, a consult's, the user's -- left so)
        gc.disable()
        query_paused = True
        paused_depth = _queries
        _collect_at = used + QUERY_COLLECT_STEP
    if _limit and used > _limit:
        if query_paused:
            gc.collect()
            used = rss()
        if used > _limit:
            raise MemoryError(budget_message())


def budget_message() -> str:
    return f"memory budget of {format_size(_limit)} exceeded"


def out_of_memory(exc: BaseException) -> bool:
    """Whether `exc` is the budget (or the machine) running out: a MemoryError,
    or the resource_error(memory) the engine made of one."""
    if isinstance(exc, MemoryError):
        return True
    from .errors import PrologError
    from .terms import Atom, Struct, deref
    term = deref(exc.term) if isinstance(exc, PrologError) else None
    if type(term) is Struct and term.name == "error" and term.args:
        formal = deref(term.args[0])
        return (type(formal) is Struct and formal.name == "resource_error" and len(formal.args) == 1
                and deref(formal.args[0]) is Atom("memory"))
    return False


def exceeded_message() -> str:
    """What a command says when a search or a program reached the budget:
    the Prolog error, the budget, and how to raise it."""
    if not _limit:
        return "resource_error(memory): the machine's memory is exhausted"
    return (f"resource_error(memory): the memory budget of {format_size(_limit)} was reached; "
            f"raise it with --memory SIZE (e.g. --memory {_suggest(_limit)}; 0 = none)")


def _suggest(nbytes: int) -> str:
    """Twice the budget, as a size the option reads."""
    double = 2 * nbytes
    for unit, size in (("G", _GIB), ("M", 1 << 20)):
        if double >= size:
            return f"{-(-double // size)}{unit}"
    return str(double)


def format_size(nbytes: int) -> str:
    for unit, size in (("GiB", _GIB), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if nbytes >= size:
            return f"{nbytes / size:.3g} {unit}"
    return f"{nbytes} bytes"


_SIZE = re.compile(r"\s*(\d+(?:\.\d+)?)\s*([kmgt]?)(?:i?b)?\s*\Z", re.IGNORECASE)


def parse_size(text: str) -> int:
    """`512M`, `2G`, `1.5GiB`, `300000000` (bytes) -> bytes; ValueError otherwise."""
    m = _SIZE.match(text)
    if not m:
        raise ValueError(f"not a memory size: {text!r} (try 512M or 2G)")
    scale = {"": 1, "k": 1 << 10, "m": 1 << 20, "g": _GIB, "t": 1 << 40}[m.group(2).lower()]
    return int(float(m.group(1)) * scale)


def apply_budget(size: str | None) -> int:
    """What a command does with `--memory SIZE` (None: the default budget):
    set the budget and cap the process's data segment above it. Returns the
    budget in bytes (0: none). ValueError for a bad SIZE."""
    budget = default_limit() if size is None else parse_size(size)
    set_memory_limit(budget)
    limit_address_space(budget)
    return budget


def limit_address_space(budget: int) -> None:
    """For a process that runs one program (the CLI): cap the data segment a
    little above the budget, so that an allocation no check foresaw fails
    with MemoryError instead of taking the machine. No-op where unsupported."""
    if not budget:
        return
    try:
        import resource
        cap = budget + max(256 << 20, budget // 8)
        soft, hard = resource.getrlimit(resource.RLIMIT_DATA)
        if hard != resource.RLIM_INFINITY:
            cap = min(cap, hard)
        if soft == resource.RLIM_INFINITY or soft > cap:
            resource.setrlimit(resource.RLIMIT_DATA, (cap, hard))
    except (ImportError, ValueError, OSError, AttributeError):
        pass


@contextmanager
def gc_paused() -> Iterator[bool]:
    """Pause the cyclic garbage collector while many acyclic objects are made
    (terms read or unpickled, clauses compiled): it runs every few hundred new
    containers, over everything made so far as the heap grows -- a third of
    the time of reading, loading or unpickling a big fact file, and 7/8 of
    unpickling one. Reference counting still frees what is dropped. Yields
    whether it paused the collector (not if it was off already).

    When the pause made more than FREEZE_AFTER objects (a big fact file),
    everything alive is frozen (gc.freeze) before the collector runs again:
    otherwise its next collections walk all of them again, young, then
    middle-aged, then old (0.33 s of a 0.86 s warm consult of 10^5 facts,
    bench/consult.py), to find no cycle -- terms are trees. The price: a
    cycle among the objects alive now that becomes garbage later (the
    generated code of a clause retracted or reconsulted) is never freed,
    the collector no longer looking at it (unless settle_heap runs: it
    unfreezes first); that is a few small objects per predicate, where a
    big file's facts are hundreds of thousands."""
    if not gc.isenabled():
        yield False
        return
    gc.disable()
    try:
        yield True
    finally:
        if gc.get_count()[0] > FREEZE_AFTER:
            gc.freeze()
        gc.enable()


FREEZE_AFTER = 200_000    # objects made during a gc_paused(), past which they are frozen


def settle_heap() -> None:
    """For a process whose big structures, once built, live as long as it
    does (a server's address space): one full collection now, over
    everything (what an earlier call froze too, so no cycle that died since
    is kept), and what survives frozen. Left to the collector, every full
    collection walks them again -- 50-100 ms each for the half million
    nodes of an OPC UA server's standard address space, on the path of
    whichever call is running then."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()


@contextmanager
def gc_resumed(paused: bool) -> Iterator[None]:
    """Inside gc_paused(): the collector running again, for code that may make
    cyclic garbage (a directive runs any goal)."""
    if not paused:
        yield
        return
    gc.enable()
    try:
        yield
    finally:
        gc.disable()
