"""Best-first and depth-first search over a ground task's compact states.

The search sees the task through a narrow interface: `task.successors(bits)`,
`task.signature(bits)`, a goal test and an estimate, both plain callables
(an estimate returns None for a dead end). Duplicates are detected by the
canonical signature; a node is reopened when a cheaper path to its
signature turns up, so A* with an admissible estimate returns an optimal
plan even if the estimate is not consistent. The cyclic garbage collector
is paused while a search runs: the search makes no reference cycles, and a
collection over a large open list costs more than the search itself.

Both searches read the process's memory every `POLL_EXPANSIONS` expanded
nodes: over the budget (recall.lang.memory, a command's --memory) they stop
with MemoryError, which the command reports as resource_error(memory), exit 2.
"""
from __future__ import annotations

import gc
import heapq
import itertools
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from recall.kb.planning.task import GroundTask
from recall.lang.memory import POLL_EXPANSIONS, check_memory

Estimate = Callable[[int], "float | None"]
INF = float("inf")
Progress = Callable[[dict[str, Any]], None]


@dataclass
class SearchResult:
    path: list[int] = field(default_factory=list)   # operation indices into task.ops
    cost: float | None = None
    expanded: int = 0
    generated: int = 0
    seconds: float = 0.0
    initial_estimate: float | None = None
    solved: bool = False
    best_f: float | None = None
    # with weight 1 and an admissible estimate, a lower bound on the cost of
    # any plan: the least f still open when the search stopped
    lower_bound: float | None = None


@contextmanager
def gc_paused() -> Iterator[None]:
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _report(progress: Progress | None, t0: float, expanded: int, generated: int, **more: Any) -> None:
    if progress is None:
        return
    seconds = time.perf_counter() - t0
    progress({"expanded": expanded, "generated": generated, "seconds": seconds,
              "nodes_per_s": expanded / seconds if seconds > 0 else 0.0, **more})


def best_first(task: GroundTask, start: int, is_goal: Callable[[int], bool], estimate: Estimate, *,
               weight: float = 1.0, max_expansions: int | None = None, progress: Progress | None = None,
               progress_every: int = 200, lazy: bool = True) -> SearchResult:
    """A* (weight 1) or weighted A* on f = g + weight * h; ties to the deeper
    node, then the older. With `lazy` a child is queued under its parent's
    bound g + max(h(parent) - cost, 0), admissible too, and estimated only
    when it reaches the front; if its own f is higher it goes back."""
    t0 = time.perf_counter()
    with gc_paused():
        h0 = estimate(start)
        out = SearchResult(initial_estimate=h0)
        if h0 is None:
            out.seconds = time.perf_counter() - t0
            return out
        counter = itertools.count()
        sig0 = task.signature(start)
        best_g: dict[Any, float] = {sig0: 0}
        h_cache: dict[Any, float | None] = {sig0: h0}
        # nodes[i] = (bits, parent node, operation): paths follow the states the
        # search saw, not signatures (an equivalent state may name other objects)
        nodes: list[tuple[int, int, int]] = [(start, -1, -1)]
        heap: list = [(weight * h0, 0, next(counter), 0, sig0, h0)]
        costs = [op.cost for op in task.ops]
        # the loop's look-ups, bound once: this loop is the search's own cost
        push, pop = heapq.heappush, heapq.heappop
        successors, child_signature = task.successors, task.child_signature
        g_of, h_of, record = best_g.get, h_cache.get, nodes.append
        expanded = generated = 0
        while heap:
            f, negg, tie, ni, sig, h = pop(heap)
            g = -negg
            bits = nodes[ni][0]
            if g_of(sig, INF) < g:
                continue
            if h is None:
                h = h_of(sig, False)
                if h is False:
                    h = h_cache[sig] = estimate(bits)
                if h is None:
                    continue
                if g + weight * h > f:
                    push(heap, (g + weight * h, negg, tie, ni, sig, h))
                    continue
            if is_goal(bits):
                path = []
                while ni > 0:
                    _, ni, k = nodes[ni]
                    path.append(k)
                path.reverse()
                out.path, out.cost, out.solved, out.best_f = path, g, True, f
                break
            expanded += 1
            if not expanded % POLL_EXPANSIONS:
                check_memory()
            if max_expansions is not None and expanded > max_expansions:
                if weight == 1.0:
                    out.lower_bound = f     # popped in f order: nothing open is cheaper
                break
            if expanded % progress_every == 1 % progress_every:   # the first expansion, then every n
                _report(progress, t0, expanded, generated, f=f, g=g, open=len(heap))
            for k, child in successors(bits):
                generated += 1
                cost = costs[k]
                g2 = g + cost
                csig = child_signature(bits, k, child)
                if g_of(csig, INF) <= g2:
                    continue
                ch = h_of(csig, False)
                if ch is None:
                    continue                    # a known dead end
                if ch is False and not lazy:
                    ch = h_cache[csig] = estimate(child)
                    if ch is None:
                        continue
                best_g[csig] = g2
                record((child, ni, k))
                if ch is not False:
                    push(heap, (g2 + weight * ch, -g2, next(counter), len(nodes) - 1, csig, ch))
                else:
                    bound = g2 + weight * max(h - cost, 0)
                    push(heap, (bound, -g2, next(counter), len(nodes) - 1, csig, None))
        out.expanded, out.generated = expanded, generated
        out.seconds = time.perf_counter() - t0
        return out


def depth_first(task: GroundTask, start: int, is_goal: Callable[[int], bool], estimate: Estimate, *,
                max_expansions: int | None = None, progress: Progress | None = None,
                progress_every: int = 200) -> SearchResult:
    """The paper's strategy: depth-first, the successor with the best f = g + h
    first (then h); backtracks from dead ends; never revisits a signature."""
    t0 = time.perf_counter()
    with gc_paused():
        h0 = estimate(start)
        out = SearchResult(initial_estimate=h0)
        visited = {task.signature(start)}
        ops = task.ops
        # stack of (bits, g, path, children still to try)
        stack: list[tuple[int, float, list[int], list]] = []
        node: tuple[int, float, list[int]] | None = (start, 0.0, [])
        expanded = generated = 0
        while node is not None:
            bits, g, path = node
            if is_goal(bits):
                out.path, out.cost, out.solved = path, g, True
                break
            expanded += 1
            if not expanded % POLL_EXPANSIONS:
                check_memory()
            if max_expansions is not None and expanded > max_expansions:
                break
            if expanded % progress_every == 1 % progress_every:   # the first expansion, then every n
                _report(progress, t0, expanded, generated, g=g, open=len(stack))
            scored = []
            for i, (k, child) in enumerate(task.successors(bits)):
                generated += 1
                sig = task.child_signature(bits, k, child)
                if sig in visited:
                    continue
                h = estimate(child)
                if h is None:
                    continue
                visited.add(sig)
                g2 = g + ops[k].cost
                scored.append(((g2 + h, h), i, (child, g2, path + [k])))
            scored.sort(key=lambda x: (x[0], x[1]), reverse=True)
            stack.append((bits, g, path, [n for _, _, n in scored]))
            node = None
            while stack:
                children = stack[-1][3]
                if children:
                    node = children.pop()
                    break
                stack.pop()
        out.expanded, out.generated = expanded, generated
        out.seconds = time.perf_counter() - t0
        return out
