"""Recovery planning guided by a retrieved plan skeleton (§4).

Search nodes are <state, plan, skeleton rest>, chosen by (a) the shortest
rest of the skeleton, (b) the shortest plan, (c) the highest similarity: the
share of the features of the consumed skeleton steps that the plan's
entities satisfy. A cluster at the front of the rest may be skipped, or
expanded into its abstract operations with the cluster kept after them (so
it repeats as often as the situation needs). An abstract step admits only
task-level operations of its class (Fig. 6) whose abstraction matches it;
logistics (the nil class) may be interleaved anywhere. The first operation
that reaches a state equivalent to the goal ends the search.

Logistics are filtered by relevance, a standard backward analysis over the
operator schemas: a nil-class operator is offered while the skeleton has
steps left only if what it adds is a precondition of an operator of a class
the next step may take, or of another relevant logistics operator (a tool
change for a disassembly, a pallet feed for a placing into a pallet). Once
the skeleton is traversed every logistics operator is offered, to reach the
goal's tools and pallets.

Skipping a cluster applies no operation, so it is taken as a free move: a
node offers the operations of every skeleton position its leading clusters
let it reach (the paper's skip node has no other successors), and
logistics leave the rest as it was, clusters unexpanded. The nodes are the
paper's; what this saves is the same logistics explored once per skipped
cluster. Redundant nodes -- same state signature, same rest -- are pruned.

`unguided` is the baseline: A* with the nominal cost_estimate and no skeleton,
under a node budget.
"""
from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass
from typing import Any

from recall.lang import Engine, writeq
from recall.lang.engine import copy_term
from recall.lang.terms import Struct, Var, deref, mklist, resolve, substitute, to_list, variables_of

from .clustering import Cluster, Item
from .conditions import parse, positive_keys
from .episodes import Episode, abstraction, class_of, feature_definitions, feature_holds
from .planner import Domain, Step, astar
from .situations import RecoveryGoal, Situation
from .state import State

DEFAULT_BUDGET = 20_000


@dataclass
class RecoveryResult:
    plan: list[str]
    steps: list[Step]
    expanded: int
    generated: int
    seconds: float
    solved: bool
    guided: bool

    @property
    def length(self) -> int:
        return len(self.plan)


# ---------------------------------------------------------------------------
# Matching abstract operations under a substitution (id(var) -> ground term).

def match(pattern: Any, ground: Any, subst: dict[int, Any]) -> dict[int, Any] | None:
    out = subst
    stack = [(pattern, ground)]
    while stack:
        p, g = stack.pop()
        p = deref(p)
        if type(p) is Var:
            bound = out.get(id(p))
            if bound is None:
                if out is subst:
                    out = dict(subst)
                out[id(p)] = g
            elif not _same(bound, g):
                return None
        elif type(p) is Struct:
            if type(g) is not Struct or g.name != p.name or len(g.args) != len(p.args):
                return None
            stack.extend(zip(p.args, g.args))
        elif not _same(p, g):
            return None
    return out


def _same(a: Any, b: Any) -> bool:
    from recall.lang.terms import term_equal
    return term_equal(a, b)




# ---------------------------------------------------------------------------
# The skeleton as the search walks it.

@dataclass(frozen=True)
class _Entry:
    kind: str                  # "step" or "cluster"
    op: Any = None             # abstract operation (step)
    features: tuple = ()
    cluster: int = -1          # index into the clusters (cluster)
    repeat: bool = False       # a step of a repetition, or a cluster kept for more repetitions

    def weight(self, clusters: list) -> int:
        """Its share of the rest's length: the abstract operations still to
        traverse. A cluster counts its operations until it has been done once;
        further repetitions are optional, so they count nothing."""
        if self.repeat:
            return 0
        return len(clusters[self.cluster].ops) if self.kind == "cluster" else 1


@dataclass
class _Node:
    state: State
    plan: tuple
    rest: tuple
    subst: dict
    verified: int = 0
    total: int = 0

    @property
    def similarity(self) -> float:
        return self.verified / self.total if self.total else 1.0


class SkeletonSearch:
    def __init__(self, domain: Domain, episode: Episode, failure: State, goal: RecoveryGoal,
                 budget: int = DEFAULT_BUDGET) -> None:
        self.domain = domain
        self.engine = domain.engine
        self.goal = goal
        self.failure = failure
        self.budget = budget
        self.definitions = feature_definitions(self.engine)
        self.clusters: list[Cluster] = []
        entries = []
        for item in episode.skeleton:
            if isinstance(item, Cluster):
                self.clusters.append(item)
                entries.append(_Entry("cluster", cluster=len(self.clusters) - 1))
            else:
                entries.append(_Entry("step", resolve(item.op), tuple(resolve(f) for f in item.features)))
        self.start = tuple(entries)
        self._abstract: dict[str, Any] = {}
        self._successors: dict[Any, list] = {}
        self._relevant: dict[frozenset, set[str]] = {}
        self._features: dict[Any, bool] = {}

    def abstract(self, step: Step) -> Any:
        a = self._abstract.get(step.op)
        if a is None:
            a = self._abstract[step.op] = abstraction(self.engine, step.op)
        return a

    def expand_cluster(self, index: int, repeat: bool = False) -> tuple:
        c = self.clusters[index]
        fresh = copy_term(Struct("c", (mklist(c.ops), mklist(c.features))))
        ops, feats = to_list(fresh.args[0]), to_list(fresh.args[1])
        out = []
        for op in ops:
            mine = tuple(f for f in feats if any(id(v) in {id(w) for w in variables_of(op)}
                                                 for v in variables_of(f)))
            out.append(_Entry("step", op, mine, repeat=repeat))
        return tuple(out)

    def heads(self, rest: tuple) -> list[tuple[_Entry, tuple]]:
        """(abstract step, rest after it) for each position that skipping the
        leading clusters reaches: a cluster's first operation (the cluster
        expanded, and kept after its operations), or the first plain step."""
        out = []
        for k, entry in enumerate(rest):
            if entry.kind == "cluster":
                ops = self.expand_cluster(entry.cluster, entry.repeat)
                kept = _Entry("cluster", cluster=entry.cluster, repeat=True)
                out.append((ops[0], ops[1:] + (kept,) + rest[k + 1:]))
                continue
            out.append((entry, rest[k + 1:]))
            break
        return out

    def relevant_nil(self, classes: set[str]) -> set[str]:
        """Names of the nil-class operators relevant to operators of `classes`."""
        key = frozenset(classes)
        hit = self._relevant.get(key)
        if hit is not None:
            return hit
        ops = self.domain.operators
        klass = {op.name: class_of(abstraction(self.engine, op.template)) for op in ops}
        needed = {p for op in ops if klass[op.name] in classes for p in _preconditions(op)}
        relevant: set[str] = set()
        changed = True
        while changed:
            changed = False
            for op in ops:
                if klass[op.name] != "nil" or op.name in relevant:
                    continue
                if any(_functor(a) in needed for a in op.add):
                    relevant.add(op.name)
                    needed |= _preconditions(op)
                    changed = True
        self._relevant[key] = relevant
        return relevant

    def length(self, rest: tuple) -> int:
        return sum(entry.weight(self.clusters) for entry in rest)

    def successors(self, state: State) -> list[tuple[Step, State]]:
        """The applicable operations of a state, once per state."""
        hit = self._successors.get(state.facts)
        if hit is None:
            hit = self._successors[state.facts] = self.domain.successors(state)
        return hit

    def rest_key(self, rest: tuple, subst: dict) -> tuple:
        out = []
        for entry in rest:
            if entry.kind == "cluster":
                out.append(("c", entry.cluster, entry.repeat))
            else:
                out.append(("s", _shape(substitute(entry.op, subst))))
        return tuple(out)

    def score(self, node: _Node, entry: _Entry, subst: dict, before: State) -> tuple[int, int]:
        verified = 0
        for f in entry.features:
            inst = resolve(substitute(f, subst))
            if self.holds(inst, self.failure) or self.holds(inst, before):
                verified += 1
        return node.verified + verified, node.total + len(entry.features)

    def holds(self, feature: Any, state: State) -> bool:
        key = (feature, state.facts)
        hit = self._features.get(key)
        if hit is None:
            hit = self._features[key] = feature_holds(self.domain, self.definitions, state, feature)
        return hit

    def run(self) -> RecoveryResult:
        t0 = time.perf_counter()
        domain = self.domain
        counter = itertools.count()
        root = _Node(self.failure, (), self.start, {})
        heap = [(self.length(root.rest), 0, 0.0, next(counter), root)]
        seen = {(domain.signature(root.state), self.rest_key(root.rest, {}))}
        expanded = generated = 0
        while heap and expanded < self.budget:
            _, _, _, _, node = heapq.heappop(heap)
            expanded += 1
            children: list[_Node] = []
            rest = node.rest
            successors = self.successors(node.state)
            for first, after in self.heads(rest):
                wanted = class_of(first.op)
                candidates = []
                for step, child in successors:
                    abs_c = self.abstract(step)
                    if class_of(abs_c) != wanted:
                        continue
                    s2 = match(first.op, abs_c, node.subst)
                    if s2 is None:
                        continue
                    verified, total = self.score(node, first, s2, node.state)
                    candidates.append((verified, _Node(child, node.plan + (step,), after, s2, verified, total)))
                # The features choose the best instantiations of the step (§3.4).
                best = max((v for v, _ in candidates), default=None)
                children.extend(n for v, n in candidates if v == best)
            relevant = self.relevant_nil({class_of(first.op) for first, _ in self.heads(rest)}) \
                if rest else None
            for step, child in successors:
                if class_of(self.abstract(step)) == "nil" and (relevant is None or step.operator.name in relevant):
                    children.append(_Node(child, node.plan + (step,), rest, node.subst,
                                          node.verified, node.total))
            for child in children:
                generated += 1
                if self.goal.reached(child.state):
                    steps = list(child.plan)
                    return RecoveryResult([s.text() for s in steps], steps, expanded, generated,
                                          time.perf_counter() - t0, True, True)
                key = (domain.signature(child.state), self.rest_key(child.rest, child.subst))
                if key in seen:
                    continue
                seen.add(key)
                heapq.heappush(heap, (self.length(child.rest), len(child.plan), -child.similarity,
                                      next(counter), child))
        return RecoveryResult([], [], expanded, generated, time.perf_counter() - t0, False, True)


def _functor(t: Any) -> tuple[str, int]:
    t = deref(t)
    return (t.name, len(t.args)) if type(t) is Struct else (getattr(t, "name", ""), 0)


def _preconditions(op: Any) -> set[tuple[str, int]]:
    """The fluent predicates an operator needs to hold (positive conditions)."""
    return positive_keys([parse(c) for c in list(op.keep) + list(op.delete)])


def _shape(t: Any) -> Any:
    """A hashable key for a term, every unbound variable the same `_`."""
    t = deref(t)
    if type(t) is Var:
        return "_"
    if type(t) is Struct:
        return (t.name,) + tuple(_shape(a) for a in t.args)
    return t


def instantiate(engine: Engine, episode: Episode, situation: Situation) -> Episode:
    """The retrieved episode with its key bound to this failure: the key's
    variables are bound by unification; info facts tie further values (the
    part type of the defective component) and are proved to bind them."""
    mark = len(engine.trail)
    try:
        if not (engine.unify(episode.fop, situation.failed_op) and engine.unify(episode.fdg, situation.diagnosis)):
            raise ValueError("the episode's key does not match this failure")
        for fact in episode.info:
            engine.prove(fact)
        term = resolve(Struct("e", (episode.fop, episode.fdg,
                                    mklist([_item_term(i) for i in episode.skeleton]))))
    finally:
        engine.undo_to(mark)
    fop, fdg, items = term.args
    from .clustering import skeleton_from_term
    reps = [i.repetitions if isinstance(i, Cluster) else 1 for i in episode.skeleton]
    skeleton = skeleton_from_term(items)
    for item, r in zip(skeleton, reps):
        if isinstance(item, Cluster):
            item.repetitions = r
    return Episode(fop, fdg, skeleton, None, [], {})


def _item_term(item: Item) -> Any:
    return item.to_term()


def recover(domain: Domain, episode: Episode, situation: Situation,
            budget: int = DEFAULT_BUDGET) -> RecoveryResult:
    bound = instantiate(domain.engine, episode, situation)
    goal = RecoveryGoal.of(domain, situation)
    return SkeletonSearch(domain, bound, situation.failure, goal, budget).run()


class _GoalDomain:
    """The domain with the recovery goal test, for the unguided baseline."""

    def __init__(self, domain: Domain, goal: RecoveryGoal) -> None:
        self._d = domain
        self._goal = goal

    def __getattr__(self, name: str) -> Any:
        return getattr(self._d, name)

    def goal_holds(self, state: State, goal: Any) -> bool:
        return self._goal.reached(state)


def unguided(domain: Domain, situation: Situation, budget: int = DEFAULT_BUDGET) -> RecoveryResult:
    """A* with the nominal estimate toward the components the expected state
    has assembled (with the fixture set), no skeleton, at most `budget` nodes."""
    goal = RecoveryGoal.of(domain, situation)
    wanted = [f for f in situation.expected.facts
              if type(f) is Struct and f.name in ("assembled", "fixture_with_product")]
    result = astar(_GoalDomain(domain, goal), situation.failure, mklist(sorted(wanted, key=writeq)),
                   max_expansions=budget)
    return RecoveryResult(result.plan, result.steps, result.expanded, result.generated, result.seconds,
                          result.solved and bool(result.plan), False)
