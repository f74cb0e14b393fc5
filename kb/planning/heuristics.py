"""Domain-independent estimates computed from the ground task alone.

The "kb" estimate (kb.planning.estimates) knows assembly; these know only
the task's operations, so they work on any kb and serve as a yardstick for
it (issue 21). All are delete relaxations: an operation's deletes, its
negative preconditions (`neg`), its nogoods and its general formulas
(`other`) are ignored, so an operation applies once its positive
preconditions (`pre`) have been reached and every fact, once reached, stays.
That over-approximates what is reachable: a goal fact the relaxation cannot
reach is unreachable, and the estimate says dead end (None).

  h_add  the sum over the goal facts of their cheapest relaxed cost, each
         fact's cost the cheapest operation adding it plus the sum of its
         preconditions' costs (Bonet & Geffner 2001). Inadmissible.
  h_ff   the cost of FF's relaxed plan: the operations reached by following
         each goal fact's best h_add supporter back to the state, each
         counted once (Hoffmann & Nebel 2001, "The FF planning system",
         JAIR 14). Inadmissible; never above h_add.
  blind  0 everywhere: A* with it is uniform-cost search, so its plans are
         optimal; it never finds a dead end (the goal test alone decides).

The goal of the relaxation is a set of fact ids every goal state holds;
the caller chooses it (the nominal goal's facts; for a recovery, the
expected state's facts that name no interchangeable object, see
kb.episodes.recovery.RecoveryProblem).

The exploration is a Dijkstra over facts with a counter per operation of
its preconditions not yet reached (the generalized Bellman-Ford of Fast
Downward's additive heuristic), stopped once every goal fact is settled.
"""
from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable

from recall.kb.planning.task import GroundTask, ones

HEURISTICS = ("kb", "ff", "add", "blind")
ADMISSIBLE = frozenset({"kb", "blind"})     # A* with these proves its plan optimal
INF = float("inf")
Estimate = Callable[[int], "float | None"]


def blind(bits: int) -> float:
    """0: no knowledge, no dead ends."""
    return 0


class Relaxation:
    """The delete relaxation of a task toward goal facts, set up once per task."""

    def __init__(self, task: GroundTask, goal: Iterable[int]) -> None:
        ops = task.ops
        self.pre = [tuple(ones(op.pre)) for op in ops]
        self.add = [tuple(ones(op.add & ~op.pre)) for op in ops]
        self.cost = [op.cost for op in ops]
        self.need = [len(p) for p in self.pre]
        self.triggers: list[list[int]] = [[] for _ in task.facts]
        for k, ps in enumerate(self.pre):
            for f in ps:
                self.triggers[f].append(k)
        self.free = [k for k, ps in enumerate(self.pre) if not ps]
        self.goal = tuple(sorted(set(goal)))
        self.goal_mask = 0
        for g in self.goal:
            self.goal_mask |= 1 << g
        self.n_facts = len(task.facts)

    def explore(self, bits: int) -> tuple[list[float], list[int], list[int]] | None:
        """(h_add cost per fact, best supporter per fact (-1: in the state or
        unreached), the operations in the order they became applicable), or
        None when a goal fact is relaxed-unreachable."""
        cost = [INF] * self.n_facts
        sup = [-1] * self.n_facts
        need = self.need[:]
        acc = [0.0] * len(need)
        opcost, add, triggers = self.cost, self.add, self.triggers
        push, pop = heapq.heappush, heapq.heappop
        heap = [(0.0, f) for f in ones(bits)]       # ascending: already a heap
        for f in ones(bits):
            cost[f] = 0.0
        fired: list[int] = []
        for k in self.free:
            fired.append(k)
            c = opcost[k]
            for g in add[k]:
                if c < cost[g]:
                    cost[g], sup[g] = c, k
                    push(heap, (c, g))
        goal_mask = self.goal_mask
        left = len(self.goal)
        while heap and left:
            c, f = pop(heap)
            if c > cost[f]:
                continue
            if goal_mask >> f & 1:
                left -= 1
                if not left:
                    break
            for k in triggers[f]:
                acc[k] += c
                need[k] -= 1
                if not need[k]:
                    fired.append(k)
                    ck = acc[k] + opcost[k]
                    for g in add[k]:
                        if ck < cost[g]:
                            cost[g], sup[g] = ck, k
                            push(heap, (ck, g))
        if left:
            return None
        return cost, sup, fired

    def h_add(self, bits: int) -> float | None:
        if bits & self.goal_mask == self.goal_mask:
            return 0
        found = self.explore(bits)
        if found is None:
            return None
        cost = found[0]
        return sum(cost[g] for g in self.goal)

    def relaxed_plan(self, bits: int) -> list[int] | None:
        """FF's relaxed plan from the state (operation indices, in an order
        valid in the relaxation), or None for a dead end."""
        if bits & self.goal_mask == self.goal_mask:
            return []
        found = self.explore(bits)
        if found is None:
            return None
        _, sup, fired = found
        plan = self._extract(sup)
        order = {k: i for i, k in enumerate(fired)}
        return sorted(plan, key=order.__getitem__)

    def h_ff(self, bits: int) -> float | None:
        if bits & self.goal_mask == self.goal_mask:
            return 0
        found = self.explore(bits)
        if found is None:
            return None
        opcost = self.cost
        return sum(opcost[k] for k in self._extract(found[1]))

    def _extract(self, sup: list[int]) -> set[int]:
        """The supporters reached back from the goal facts (state facts have none)."""
        plan: set[int] = set()
        marked = set(self.goal)
        stack = list(self.goal)
        pre = self.pre
        while stack:
            k = sup[stack.pop()]
            if k < 0 or k in plan:
                continue
            plan.add(k)
            for p in pre[k]:
                if p not in marked:
                    marked.add(p)
                    stack.append(p)
        return plan


def relaxed_estimate(name: str, task: GroundTask, goal: Iterable[int]) -> Estimate:
    """The task-only estimate `name` ("ff", "add" or "blind") toward the goal facts."""
    if name == "blind":
        return blind
    if name == "ff":
        return Relaxation(task, goal).h_ff
    if name == "add":
        return Relaxation(task, goal).h_add
    raise ValueError(f"unknown heuristic {name!r} (task-only: ff, add, blind)")
