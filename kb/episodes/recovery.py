"""Recovery planning: guided by a retrieved plan skeleton (§4), completed by a
search that never gives up, and a quick answer when no recovery exists.

`plan_recovery` is the entry point (the supervisor calls it directly):

  1. The ground task from the failure state (kb.planning.grounding) and the recovery
     estimate toward the expected state (kb.planning.estimates). If the estimate finds
     a dead end at the start -- a part type short with no feeder, say a
     defective part and no other of its type in stock -- or a fact the expected state needs
     is unreachable even with every delete ignored, or the expected state
     holds more sound objects of a replaced type outside the stock than the
     cell has or can feed (spares the nominal plan left on the table, say),
     no recovery exists: the result says so, and why, in well under a second.
  2. The lookup (kb.episodes.lookup), per candidate episode: the skeleton
     instantiated step by step with no heuristic, the features choosing the
     bindings, logistics bridging the steps, bounded backtracking; a plan
     the domain's goal test accepts is the recovery (`reuse` "lookup").
     Where it does not lead there within its few states, the memoized views
     it built stay warm for the guided search.
  3. The skeleton-guided search (when an episode is given). Nodes are
     <state, plan, skeleton rest>. An abstract step admits only operations of
     its class (Fig. 6) whose abstraction matches it; logistics (the nil
     class) may be interleaved anywhere, filtered by relevance while the
     skeleton has steps left (a backward analysis over the operator schemas:
     a nil-class operator is offered only if what it adds is a precondition
     of an operator of a class the next step may take, or of another relevant
     logistics operator). A cluster may be skipped, or expanded with the
     cluster kept after its operations, so it repeats as often as the
     situation needs. Goal-aware: a node whose estimate says the expected
     state is unreachable is never made; a node whose rest cannot do the work
     the estimate counts (fewer disassembly or assembly steps left than
     components to take off or put on) is pruned; nodes are ordered by plan
     length + estimate, then the shortest skeleton rest, then the deeper
     node, then the higher similarity (the share of the features of the
     consumed steps that hold), so the skeleton chooses among the nodes the
     estimate finds equally good. Redundant nodes (same signature, same
     rest) are pruned.
  4. When the guided search fails or the skeleton does not fit (it is given
     50 + 4 x the initial estimate nodes), the complete fallback: A* with
     the recovery estimate, optimal; if a wide plateau of equal estimates
     holds it past 2000 + 100 x the initial estimate nodes, weighted A*
     (weight 1.5, then 3) with the rest of the budget.
     `solved_by` says which of the two found the plan.

`plan_recovery(..., guided=False)` is the fallback alone, for comparison.
"""
from __future__ import annotations

import heapq
import itertools
import time
import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from recall.kb.conditions import parse, positive_keys
from recall.kb.episodes.clustering import Cluster, skeleton_from_term
from recall.kb.episodes.composition import co_diagnoses, compose, first_order, orders
from recall.kb.episodes.learning import Episode, ReadRecorder, abstraction, class_of
from recall.kb.episodes.lookup import SkeletonLookup, lookup_budget
from recall.kb.episodes.situations import GoalVocabulary, RecoveryGoal, Situation, goal_of
from recall.kb.planning.estimates import AssemblyEstimate, Target, fluent_roles
from recall.kb.planning.grounding import match_ground as match
from recall.kb.planning.heuristics import ADMISSIBLE, HEURISTICS, relaxed_estimate
from recall.kb.planning.planner import Domain, Step, step_of
from recall.kb.planning.search import best_first, gc_paused
from recall.kb.planning.task import GroundTask, ones
from recall.kb.state import State
from recall.lang import Engine, writeq
from recall.lang.terms import (
    Atom,
    Struct,
    Var,
    copy_term,
    deref,
    functor_key,
    mklist,
    resolve,
    substitute,
    to_list,
    variables_of,
)

DEFAULT_BUDGET = 20_000
# The guided search's share before the fallback takes over: where the skeleton
# fits, it expands about as many nodes as the plan is long (the estimate is
# close), so a small multiple of the estimate is plenty.
GUIDED_NODES = (50, 4)      # 50 + 4 x the initial estimate, at most a quarter of the budget
# The fallback's rounds: (weight on the estimate, nodes: a share of the budget,
# or for A* 2000 + 100 x the initial estimate: a node costs some tens of
# microseconds, and A* proves its plan optimal).
FALLBACK = ((1.0, None), (1.5, 0.4), (3.0, 1.0))
A_STAR_NODES = (2000, 100)
PAPER_NODES = (50, 30)       # the paper order's share: 50 + 30 x the skeleton's length squared
CANDIDATES = 4               # the most specific, newest matching episodes whose skeletons are tried

Progress = Callable[[dict[str, Any]], None]


@dataclass
class RecoveryResult:
    """What a recovery search found; built by keyword (only the time is required)."""

    seconds: float
    plan: list[str] = field(default_factory=list)
    steps: list[Step] = field(default_factory=list)
    expanded: int = 0
    generated: int = 0
    solved: bool = False
    guided: bool = False                  # stored episodes matched the failure
    solved_by: str | None = None          # "skeleton", "fallback", or None
    unsolvable: bool = False              # proved: no recovery exists
    reason: str | None = None             # why not (unsolvable, or the budget ran out)
    episode: int | None = None            # the stored episode that guided it
    initial_estimate: float | None = None
    search_seconds: float = 0.0           # of `seconds`, the searches (not the grounding)
    optimal: bool = False                 # proved: no recovery is cheaper (see plan_recovery)
    cost: float | None = None
    matched: int = 0                      # stored episodes whose key unified with the failure
    warnings: list[str] = field(default_factory=list)   # episodes skipped, and why
    heuristic: str = "kb"                 # the searches' estimate (kb.planning.heuristics.HEURISTICS)
    reuse: str | None = None              # solved by a skeleton: "lookup" (no search) or "search" (guided)
    tried: list[int] = field(default_factory=list)   # the stored episodes whose skeletons were tried, in order
    retrieved_by: str | None = None       # solved by a skeleton found by its "key" or by the "taxonomy"

    @property
    def length(self) -> int:
        return len(self.plan)

    def to_json(self) -> dict[str, Any]:
        return {"plan": self.plan, "length": self.length, "solved": self.solved, "solved_by": self.solved_by,
                "unsolvable": self.unsolvable, "reason": self.reason, "expanded": self.expanded,
                "generated": self.generated, "seconds": round(self.seconds, 4),
                "search_seconds": round(self.search_seconds, 4), "episode": self.episode,
                "estimate": self.initial_estimate, "cost": self.cost, "optimal": self.optimal,
                "heuristic": self.heuristic, "reuse": self.reuse, "retrieved_by": self.retrieved_by}


# ---------------------------------------------------------------------------
# The skeleton as the search walks it.

@dataclass(frozen=True)
class _Entry:
    kind: str                  # "step" or "cluster"
    op: Any = None             # abstract operation (step)
    features: tuple = ()
    cluster: int = -1          # index into the clusters (cluster)
    repeat: bool = False       # a step of a repetition, or a cluster kept for more repetitions
    optional: bool = False     # a step that may be skipped (kb.episodes.composition)

    def weight(self, clusters: list) -> int:
        """Its share of the rest's length: the abstract operations still to
        traverse. A cluster counts its operations until it has been done once;
        further repetitions are optional, so they count nothing, and neither
        does an optional step."""
        if self.repeat or self.optional:
            return 0
        return len(clusters[self.cluster].ops) if self.kind == "cluster" else 1


class RecoveryProblem:
    """A failure as the searches see it: the ground task, the start, the goal
    test and the estimate.

    `estimate` is the searches' heuristic: the kb's recovery estimate
    (`kb_estimate`, "kb") or one of the task only (kb.planning.heuristics),
    whose relaxed goal is the goal's `required` facts -- those naming no
    object, which every goal state holds as they are; the facts about
    objects are matched up to equivalence, so no one fact of them is
    required. The proof that no recovery exists always uses the kb estimate."""

    def __init__(self, domain: Domain, failure: State, expected: State, replaced_types: set[Any],
                 heuristic: str = "kb") -> None:
        if heuristic not in HEURISTICS:
            raise ValueError(f"unknown heuristic {heuristic!r} ({', '.join(HEURISTICS)})")
        self.domain = domain
        goal_facts = sorted(expected.facts, key=writeq)
        self.task: GroundTask = domain.task(failure, mklist(goal_facts))
        self.start = self.task.bits(failure)
        self.failure = failure
        self.goal = RecoveryGoal(domain, expected, replaced_types)
        self.required = 0
        self.unreachable = [f for f in self.goal.required if not self.task.fact_bit(f)]
        for f in self.goal.required:
            self.required |= self.task.fact_bit(f)
        target = Target.from_facts(goal_facts, exact=True, roles=fluent_roles(domain.engine))
        self.kb_estimate: Any = (AssemblyEstimate(domain.engine, self.task, target) if target is not None
                                 and ("compiled_estimate", 1) in domain.engine.preds else (lambda bits: 0))
        self.heuristic = heuristic
        self.estimate: Any = (self.kb_estimate if heuristic == "kb"
                              else relaxed_estimate(heuristic, self.task, ones(self.required)))
        self._reached: dict[int, bool] = {}

    def reached(self, bits: int) -> bool:
        if bits & self.required != self.required:
            return False
        hit = self._reached.get(bits)
        if hit is None:
            hit = self._reached[bits] = self.goal.reached(self.task.state(bits))
        return hit

    def no_recovery(self) -> str | None:
        """Why no recovery exists, or None when one may."""
        why = None
        est = self.kb_estimate
        if est(self.start) is None:
            why = getattr(est, "reason", None) or "the expected state is unreachable"
        if self.unreachable:
            facts = ", ".join(writeq(f) for f in self.unreachable)
            return f"{facts} cannot be reached from the failure state" + (f": {why}" if why else
                                                                          " by any sequence of operations")
        fed = getattr(est, "feeder_parts", None)
        if why is None and fed is not None:
            why = self.goal.shortage(self.failure, len(self.task.pool), fed)
        return why


ORDERS = ("f", "paper")
# The node orders of the skeleton-guided search:
#   f      g + h first (the estimate leads), then the skeleton's rest, the
#          longest plan, the feature similarity: with an admissible estimate
#          the plans are as short as the estimate allows, and the skeleton
#          breaks the ties (the default: recall's estimate is admissible and
#          knows the assembly, so it finds the plan with fewest nodes);
#   paper  the paper's order (section 4): the shortest skeleton rest, then the
#          shortest plan, then the highest feature similarity, the heuristic
#          only breaking the ties left -- the skeleton carries the search, so
#          a heuristic nobody wrote for the failure (blind) still finds it.
DEFAULT_ORDER = "f"


class SkeletonSearch:
    def __init__(self, problem: RecoveryProblem, episode: Episode, failure: State, budget: int,
                 lazy: bool = True, order: str = DEFAULT_ORDER) -> None:
        if order not in ORDERS:
            raise ValueError(f"unknown node order {order!r} (choose from {', '.join(ORDERS)})")
        self.problem = problem
        self.order = order
        # where the feature similarity sits in a queue entry: what comes
        # before it decides a tie, and a tied node is scored there
        self.similarity_at = 3 if order == "f" else 2
        self.lazy = lazy                # score a node only when the order needs it (else: when made)
        self.domain = problem.domain
        self.engine = self.domain.engine
        self.task = problem.task
        self.failure = failure
        self.budget = budget
        self.has_features = ("feature", 2) in self.engine.preds
        self.clusters: list[Cluster] = []
        entries = []
        for item in episode.skeleton:
            if isinstance(item, Cluster):
                self.clusters.append(item)
                entries.append(_Entry("cluster", cluster=len(self.clusters) - 1))
            else:
                entries.append(_Entry("step", resolve(item.op), tuple(resolve(f) for f in item.features),
                                      optional=item.optional))
        self.start = tuple(entries)
        self._abstract: dict[int, Any] = {}
        self._successors: dict[int, tuple] = {}
        self._relevant: dict[frozenset, set[str]] = {}
        self._preconditions: dict[str, set[tuple[str, int]]] = {}   # operator name -> its fluents
        # ground feature -> [(mask of the facts its proofs read, {those facts: holds})]
        self._features: dict[Any, list[tuple[int, dict[int, bool]]]] = {}
        self._fluent_masks: dict[tuple[str, int], int] = {}
        self._copies: dict[tuple[int, bool], list[tuple[tuple, frozenset]]] = {}
        self._entry_vars: dict[int, tuple[_Entry, tuple[int, ...]]] = {}
        self._feature_instances: dict[tuple, list[tuple[Any, bool]]] = {}
        self._classes: list[str | None] = [None] * len(problem.task.ops)
        self._rests: dict[int, list] = {}
        self._afters: dict[tuple, tuple] = {}
        self._kept: dict[int, _Entry] = {}
        self._rest_keys: dict[tuple, tuple] = {}
        self._states: dict[int, State] = {}
        self._capacity: dict[tuple, tuple] = {}
        self._op_vars: dict[int, tuple[Any, list]] = {}
        self._op_shapes: dict[tuple, Any] = {}
        self._known: set | None = None

    def abstract(self, k: int) -> Any:
        a = self._abstract.get(k)
        if a is None:
            a = self._abstract[k] = ground_abstraction(self.domain, self.task.ops[k].op)
        return a

    def op_class(self, k: int) -> str:
        """The class of ground operation k's abstraction."""
        c = self._classes[k]
        if c is None:
            c = self._classes[k] = class_of(self.abstract(k))
        return c

    def expand_cluster(self, index: int, repeat: bool, subst: dict, rest: tuple) -> tuple:
        """The cluster's operations with variables of their own (each
        repetition binds other entities): a copy made before, if this node
        neither binds its variables nor still has its steps to do, else a new one."""
        copies = self._copies.setdefault((index, repeat), [])
        pending = {id(e.op) for e in rest if e.kind == "step"}
        for ops, var_ids in copies:
            if not any(v in subst for v in var_ids) and not any(id(e.op) in pending for e in ops):
                return ops
        c = self.clusters[index]
        fresh = copy_term(Struct("c", (mklist(c.ops), mklist(c.features))))
        ops, feats = to_list(fresh.args[0]), to_list(fresh.args[1])
        out = []
        feature_vars = [(f, {id(v) for v in variables_of(f)}) for f in feats]
        for op in ops:
            own = {id(v) for v in variables_of(op)}
            mine = tuple(f for f, vs in feature_vars if not own.isdisjoint(vs))
            out.append(_Entry("step", op, mine, repeat=repeat))
        made = tuple(out)
        copies.append((made, frozenset(id(v) for v in variables_of(fresh))))
        return made

    def heads(self, rest: tuple, subst: dict) -> list[tuple[_Entry, tuple]]:
        """(abstract step, rest after it) for each position that skipping the
        leading clusters and optional steps reaches: a cluster's first
        operation (the cluster expanded, and kept after its operations), or
        the first plain step."""
        out = []
        for k, entry in enumerate(rest):
            if entry.kind == "cluster":
                ops = self.expand_cluster(entry.cluster, entry.repeat, subst, rest)
                out.append((ops[0], self._after(ops, entry.cluster, rest, k)))
                continue
            out.append((entry, self._after((), -1, rest, k)))
            if not entry.optional:
                break
        return out

    def _after(self, ops: tuple, cluster: int, rest: tuple, k: int) -> tuple:
        """The rest after the head at position k of `rest`: a cluster copy's
        other operations, the cluster kept, and what follows (cluster -1: a
        plain step, only what follows). The same tuple for the same parts, so
        what is memoized by rest (its length, variables, keys) is found again."""
        key = (id(ops), id(rest), k)
        hit = self._afters.get(key)
        if hit is None or hit[0] is not ops or hit[1] is not rest:
            if cluster < 0:
                after = rest[k + 1:]
            else:
                kept = self._kept.get(cluster)
                if kept is None:
                    kept = self._kept[cluster] = _Entry("cluster", cluster=cluster, repeat=True)
                after = ops[1:] + (kept,) + rest[k + 1:]
            hit = self._afters[key] = (ops, rest, after)
        return hit[2]

    def relevant_nil(self, classes: set[str]) -> set[str]:
        """Names of the nil-class operators relevant to operators of `classes`."""
        key = frozenset(classes)
        hit = self._relevant.get(key)
        if hit is not None:
            return hit
        ops = self.domain.operators
        klass = operator_classes(self.domain)
        pre = self._preconditions
        if not pre:
            pre.update((op.name, _preconditions(op)) for op in ops)
        needed = {p for op in ops if klass[op.name] in classes for p in pre[op.name]}
        relevant: set[str] = set()
        changed = True
        while changed:
            changed = False
            for op in ops:
                if klass[op.name] != "nil" or op.name in relevant:
                    continue
                if any(functor_key(a) in needed for a in op.add):
                    relevant.add(op.name)
                    needed |= pre[op.name]
                    changed = True
        self._relevant[key] = relevant
        return relevant

    def _of_rest(self, rest: tuple) -> list:
        """[rest, length, capacity, its steps' variables] of a rest, the last
        three filled when first asked (the children of a node share their rests)."""
        hit = self._rests.get(id(rest))
        if hit is None or hit[0] is not rest:
            hit = self._rests[id(rest)] = [rest, None, None, None]
        return hit

    def length(self, rest: tuple) -> int:
        known = self._of_rest(rest)
        if known[1] is None:
            known[1] = sum(entry.weight(self.clusters) for entry in rest)
        return known[1]

    def capacity(self, rest: tuple) -> tuple[float, float]:
        """How many disassembly and assembly steps the rest can still take
        (a cluster that holds one: any number)."""
        known = self._of_rest(rest)
        if known[2] is None:
            known[2] = self._capacity_of(rest)
        return known[2]

    def _capacity_of(self, rest: tuple) -> tuple[float, float]:
        key = tuple((e.kind, e.cluster, class_of(e.op) if e.kind == "step" else "") for e in rest)
        hit = self._capacity.get(key)
        if hit is not None:
            return hit
        off = on = 0.0
        for e in rest:
            classes = [class_of(o) for o in self.clusters[e.cluster].ops] if e.kind == "cluster" \
                else [class_of(e.op)]
            many = float("inf") if e.kind == "cluster" else 1
            if "disassemble" in classes:
                off += many
            if "assemble" in classes:
                on += many
        hit = self._capacity[key] = (off, on)
        return hit

    def offered(self, bits: int) -> tuple[dict[str, list[tuple[int, int]]], list[tuple[int, int, str]]]:
        """The state's successors as the skeleton takes them: (operation,
        child) by the class of the operation's abstraction, in the task's
        order, and the logistics ones (class nil) with their operator's name."""
        hit = self._successors.get(bits)
        if hit is None:
            by_class: dict[str, list[tuple[int, int]]] = {}
            nil: list[tuple[int, int, str]] = []
            ops = self.task.ops
            classes = self._classes
            for k, child in self.task.successors(bits):
                c = classes[k]
                if c is None:
                    c = self.op_class(k)
                if c == "nil":
                    nil.append((k, child, ops[k].operator.name))
                else:
                    by_class.setdefault(c, []).append((k, child))
            hit = self._successors[bits] = (by_class, nil)
        return hit

    def rest_key(self, rest: tuple, subst: dict) -> tuple:
        """The rest as a structure, its variables replaced by their values
        (unbound ones all alike): memoized by the values of its variables."""
        known = self._of_rest(rest)
        if known[3] is None:
            known[3] = tuple({id(v): None for e in rest if e.kind == "step" for v in variables_of(e.op)})
        key = (id(rest), tuple(subst.get(v) for v in known[3]))
        hit = self._rest_keys.get(key)
        if hit is None:
            hit = self._rest_keys[key] = self._rest_key(rest, subst)
        return hit

    def _rest_key(self, rest: tuple, subst: dict) -> tuple:
        out = []
        for entry in rest:
            if entry.kind == "cluster":
                out.append(("c", entry.cluster, entry.repeat))
            else:
                out.append(("s", self._op_shape(entry.op, subst)))
        return tuple(out)

    def _op_shape(self, op: Any, subst: dict) -> Any:
        """_shape(substitute(op, subst)), memoized by the values of op's own
        variables (a rest is keyed once per child: most of its steps are bound
        as they were at the parent)."""
        hit = self._op_vars.get(id(op))
        if hit is None:
            hit = self._op_vars[id(op)] = (op, variables_of(op))
        key = (id(op), tuple(_shape(subst[id(v)]) if id(v) in subst else "_" for v in hit[1]))
        shape = self._op_shapes.get(key)
        if shape is None:
            shape = self._op_shapes[key] = _shape(substitute(op, subst))
        return shape

    def score(self, verified0: int, total0: int, entry: _Entry, subst: dict, before: int) -> tuple[int, int]:
        """Features hold in the failure state, or (for an entity the recovery
        made: a new object) in the state where the entity is first used."""
        verified = 0
        start = self.problem.start
        for inst, new in self._instances(entry, subst):
            if self.holds(inst, start) or (new and self.holds(inst, before)):
                verified += 1
        return verified0 + verified, total0 + len(entry.features)

    def _scored(self, nodes: list[tuple], ni: int) -> tuple[int, int]:
        """(verified, total) of node ni, scoring the unscored nodes above it first."""
        chain = []
        while nodes[ni][6] is None:
            chain.append(ni)
            ni = nodes[ni][1]
        v, t = nodes[ni][6], nodes[ni][7]
        for ni in reversed(chain):
            node = nodes[ni]
            if node[8] is not None:
                v, t = self.score(v, t, node[8], node[4], nodes[node[1]][0])
            nodes[ni] = node[:6] + (v, t, None)
        return v, t

    def _instances(self, entry: _Entry, subst: dict) -> list[tuple[Any, bool]]:
        """(the feature instantiated, whether it names a new entity) for each
        feature of the entry, by the values its variables take."""
        own = self._entry_vars.get(id(entry))
        if own is None:
            own = self._entry_vars[id(entry)] = (entry, tuple({id(v): None for f in entry.features
                                                               for v in variables_of(f)}))
        key = (id(entry), tuple(subst.get(v) for v in own[1]))
        hit = self._feature_instances.get(key)
        if hit is None:
            hit = []
            for f in entry.features:
                inst = resolve(substitute(f, subst))
                hit.append((inst, self._new_entity(inst)))
            self._feature_instances[key] = hit
        return hit

    def _new_entity(self, feature: Any) -> bool:
        known = self._known
        if known is None:
            known = self._known = {a for f in self.failure.facts if type(f) is Struct for a in f.args}
        return any(a not in known for a in deref(feature).args) if type(deref(feature)) is Struct else False

    def holds(self, feature: Any, bits: int) -> bool:
        """Whether the ground feature holds in the state, proved once for all
        the states that have the same facts of the fluents its proof reads (a
        proof that reads none -- the contacts and precedence graphs, say --
        holds in every state alike)."""
        known = self._features.get(feature)
        if known is None:
            known = self._features[feature] = []
            if variables_of(feature):
                known.append((0, {0: False}))
        for mask, answers in known:
            hit = answers.get(bits & mask)
            if hit is not None:
                return hit
        state = self._states.get(bits)
        if state is None:
            state = self._states[bits] = self.task.state(bits)
        reader = ReadRecorder(state)
        # feature_holds's proof as one goal: the engine picks the feature/2
        # clauses by the feature's functor and renames them itself
        hit = False
        if self.has_features:
            cond = Var()
            with self.engine.overlay(reader):
                hit = self.engine.once(Struct(",", (Struct("feature", (feature, cond)), Struct("holds", (cond,)))))
        mask = 0
        for key in reader.read:
            mask |= self._fluent_mask(key)
        for m, answers in known:
            if m == mask:
                answers[bits & mask] = hit
                break
        else:
            known.append((mask, {bits & mask: hit}))
        return hit

    def _fluent_mask(self, key: tuple[str, int]) -> int:
        """The bits of the facts of one fluent (name, arity) a State shows."""
        mask = self._fluent_masks.get(key)
        if mask is None:
            mask = 0
            for i, f in enumerate(self.task.facts):
                if functor_key(f) == key:
                    mask |= 1 << i
            mask = self._fluent_masks[key] = mask & ~self.task.hidden
        return mask

    def run(self, progress: Progress | None = None) -> tuple[list[int] | None, int, int]:
        """The plan (operation indices) or None, with the nodes expanded and generated."""
        problem = self.problem
        task = self.task
        est = problem.estimate
        counter = itertools.count()
        h0 = est(problem.start)
        if h0 is None:
            return None, 0, 0
        # nodes: (bits, parent node, operation, rest, subst, g, verified, total,
        # the step whose features are still to score); verified and total are
        # None until the node is scored (a logistics step: step None)
        nodes: list[tuple] = [(problem.start, -1, -1, self.start, {}, 0, 0, 0, None)]
        heap = [self.entry(0, h0, self.length(self.start), 0.0, next(counter), 0)]
        at = self.similarity_at
        seen = {(task.signature(problem.start), self.rest_key(self.start, {}))}
        h_of: dict[Any, float | None] = {}
        expanded = generated = 0
        t0 = time.perf_counter()
        while heap and expanded < self.budget:
            top = heapq.heappop(heap)
            ni = top[-1]
            node = nodes[ni]
            if node[6] is None and heap and heap[0][:at] == top[:at]:
                # queued with the best similarity there is, and tied with
                # another node on all else: scored now, and queued again if
                # its own is less (the order stays the one the similarities
                # give; a node no other ties with is expanded unscored)
                v, t = self._scored(nodes, ni)
                node = nodes[ni]
                similarity = -(v / t if t else 1.0)
                if similarity != top[at]:
                    heapq.heappush(heap, top[:at] + (similarity,) + top[at + 1:])
                    continue
            bits, _, _, rest, subst, g = node[:6]
            expanded += 1
            if progress is not None and expanded % 200 == 1:      # the first expansion, then every 200
                secs = time.perf_counter() - t0
                progress({"expanded": expanded, "generated": generated, "open": len(heap), "seconds": secs,
                          "nodes_per_s": expanded / secs if secs else 0.0, "f": heap[0][0] if heap else None,
                          "search": "skeleton"})
            by_class, nil = self.offered(bits)
            children: list[tuple] = []
            heads = self.heads(rest, subst)
            for first, after in heads:
                for k, child in by_class.get(class_of(first.op), ()):
                    s2 = match(first.op, self.abstract(k), subst)
                    if s2 is None:
                        continue
                    children.append((child, k, after, s2, first))
            relevant = self.relevant_nil({class_of(first.op) for first, _ in heads}) if rest else None
            for k, child, name in nil:
                if relevant is None or name in relevant:
                    children.append((child, k, rest, subst, None))
            own_key = None                  # the rest key of this node (its logistics children keep it)
            for child, k, crest, csubst, step in children:
                generated += 1
                g2 = g + task.ops[k].cost
                if problem.reached(child):
                    path = [k]
                    while ni > 0:
                        path.append(nodes[ni][2])
                        ni = nodes[ni][1]
                    path.reverse()
                    return path, expanded, generated
                sig = task.child_signature(bits, k, child)
                if step is None:
                    if own_key is None:
                        own_key = self.rest_key(rest, subst)
                    key = (sig, own_key)
                else:
                    key = (sig, self.rest_key(crest, csubst))
                if key in seen:
                    continue
                seen.add(key)
                h = h_of.get(sig, False)
                if h is False:
                    h = h_of[sig] = est(child)
                    work = (getattr(est, "removals", 0), getattr(est, "assemblies", 0))
                    h_of[("work", sig)] = work
                if h is None:
                    continue                           # the expected state is unreachable from it
                off, on = self.capacity(crest)
                need_off, need_on = h_of[("work", sig)]
                if off < need_off or on < need_on:
                    continue                           # the rest cannot do the work left
                # the similarity only orders the nodes kept: a child is scored
                # when it reaches the front tied with another (a logistics
                # step's child has its parent's)
                verified = node[6]              # never None when not lazy: every node scored when made
                if not self.lazy and step is not None:
                    v, t = self.score(verified, node[7], step, csubst, bits)
                    nodes.append((child, ni, k, crest, csubst, g2, v, t, None))
                    similarity = -(v / t if t else 1.0)
                elif step is None and verified is not None:
                    total = node[7]
                    nodes.append((child, ni, k, crest, csubst, g2, verified, total, None))
                    similarity = -(verified / total if total else 1.0)
                else:
                    nodes.append((child, ni, k, crest, csubst, g2, None, None, step))
                    similarity = -1.0
                heapq.heappush(heap, self.entry(g2, h, self.length(crest), similarity, next(counter),
                                                len(nodes) - 1))
        return None, expanded, generated

    def entry(self, g: float, h: float, rest: int, similarity: float, tie: int, index: int) -> tuple:
        """A node's place in the queue, by the search's order (ORDERS)."""
        if self.order == "f":
            return (g + h, rest, -g, similarity, tie, index)
        return (rest, g, similarity, h, tie, index)


@dataclass
class _Taxonomy:
    """What a domain's operator taxonomy answers, read once per domain."""
    pairs: list[tuple[Any, Any]]                                   # op(Template, Abstract), in order
    by_functor: dict[tuple[str, int], list[tuple[Any, Any, Any]]] = field(default_factory=dict)
    abstractions: dict[Any, Any] = field(default_factory=dict)     # ground operation -> abstraction
    classes: dict[str, str] | None = None                          # operator name -> class


_TAXONOMIES: weakref.WeakKeyDictionary[Domain, _Taxonomy] = weakref.WeakKeyDictionary()


def _taxonomy(domain: Domain) -> _Taxonomy:
    hit = _TAXONOMIES.get(domain)
    if hit is None:
        hit = _TAXONOMIES[domain] = _Taxonomy(_taxonomy_pairs(domain.engine))
    return hit


def operator_classes(domain: Domain) -> dict[str, str]:
    """Operator name -> its class in the operator taxonomy (Fig. 6)."""
    tax = _taxonomy(domain)
    if tax.classes is None:
        tax.classes = {op.name: _class_of_template(domain, op.template) for op in domain.operators}
    return tax.classes


def _class_of_template(domain: Domain, template: Any) -> str:
    """The class of the first taxonomy pair whose template unifies with the
    operator's (abstract_operation/2's answer, without a proof per operator)."""
    e = domain.engine
    key = functor_key(template)
    for tmpl, abstract in _taxonomy(domain).pairs:
        if functor_key(tmpl) != key:
            continue
        mark = len(e.trail)
        fresh = copy_term(Struct("p", (tmpl, abstract)))
        try:
            if e.unify(fresh.args[0], template):
                return class_of(fresh.args[1])
        finally:
            e.undo_to(mark)
    return class_of(abstraction(e, template))


def _pairs_for(tax: _Taxonomy, key: tuple[str, int]) -> list[tuple[Any, Any, Any]]:
    """The taxonomy pairs whose template can match a term of this functor, in
    order, each with its projection (see _projection)."""
    hit = tax.by_functor.get(key)
    if hit is None:
        hit = tax.by_functor[key] = [(t, a, _projection(t, a)) for t, a in tax.pairs
                                     if type(deref(t)) is Var or functor_key(t) == key]
    return hit


def _projection(template: Any, abstract: Any) -> tuple | None:
    """A pair whose template is a functor over distinct variables matches
    every term of that functor, and its abstraction picks the term's
    arguments by position: (the abstraction's name or the atom, per argument
    the position it takes or None and the constant). None for another pair."""
    template, abstract = deref(template), deref(abstract)
    if type(template) is not Struct:
        return None
    where = {}
    for i, a in enumerate(template.args):
        a = deref(a)
        if type(a) is not Var or id(a) in where:
            return None
        where[id(a)] = i
    if type(abstract) is not Struct:
        return (abstract, None) if not variables_of(abstract) else None
    args = []
    for a in abstract.args:
        a = deref(a)
        if type(a) is Var:
            if id(a) not in where:
                return None
            args.append((where[id(a)], None))
        elif variables_of(a):
            return None
        else:
            args.append((None, a))
    return (abstract.name, tuple(args))


def abstraction_of(domain: Domain, op: Any) -> Any:
    """The abstraction of a ground operation (or an operator's template), once
    per domain. Ground operations are matched against the taxonomy's
    op(Template, Abstract) pairs, read once (abstract_operation/2 takes the
    first that matches, as this does)."""
    if variables_of(op):
        return abstraction(domain.engine, op)
    return ground_abstraction(domain, op)


def ground_abstraction(domain: Domain, op: Any) -> Any:
    """abstraction_of for an operation known to be ground."""
    tax = _taxonomy(domain)
    hit = tax.abstractions.get(op)
    if hit is None:
        for tmpl, abstract, projection in _pairs_for(tax, functor_key(op)):
            if projection is not None:
                name, args = projection
                hit = name if args is None else Struct(name, tuple(
                    op.args[i] if i is not None else c for i, c in args))
                break
            b = match(tmpl, op, {})
            if b is not None:
                hit = resolve(substitute(abstract, b))
                break
        else:
            hit = abstraction(domain.engine, op)
        tax.abstractions[op] = hit
    return hit


def _taxonomy_pairs(engine: Engine) -> list[tuple[Any, Any]]:
    """The op(Template, Abstract) values of the abstract_operator classes, in
    the order abstract_operation/2 tries them."""
    cls, t, a = Var(), Var(), Var()
    goal = Struct(",", (Struct("get_value", (cls, Atom("isa"), Atom("abstract_operator"))),
                        Struct("get_value", (cls, Atom("abstracts"), Struct("op", (t, a))))))
    if ("abstract_operation", 2) not in engine.preds:
        return []
    out = []
    for _ in engine.run(goal):
        pair = copy_term(resolve(Struct("p", (t, a))))
        out.append((pair.args[0], pair.args[1]))
    return out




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


def instantiate(engine: Engine, episode: Episode, failed_op: Any, diagnosis: Any) -> Episode | None:
    """The retrieved episode with its key bound to this failure: the key's
    variables are bound by unification; info facts tie further values (the
    part type of the defective component) and are proved to bind them.
    None when the key does not match. With `diagnosis` None (an episode of
    another diagnosis class, found by the taxonomy) only the failed
    operation is unified: the variables of the episode's own diagnosis are
    left to the skeleton's search to bind."""
    mark = len(engine.trail)
    try:
        if not (engine.unify(episode.fop, failed_op) and (diagnosis is None or engine.unify(episode.fdg, diagnosis))):
            return None
        for fact in episode.info:
            engine.prove(fact)
        term = resolve(Struct("e", (episode.fop, episode.fdg, mklist([i.to_term() for i in episode.skeleton]))))
    finally:
        engine.undo_to(mark)
    fop, fdg, items = term.args
    reps = [i.repetitions if isinstance(i, Cluster) else 1 for i in episode.skeleton]
    skeleton = skeleton_from_term(items)
    for item, r in zip(skeleton, reps):
        if isinstance(item, Cluster):
            item.repetitions = r
    return Episode(fop, fdg, skeleton, None, [], {})


def _facts(state: State | Iterable[Any], domain: Domain) -> State:
    return state if isinstance(state, State) else domain.state(state)


def plan_recovery(domain: Domain, failure: State | Iterable[Any], failed_op: Any, diagnosis: Any,
                  expected: State | Iterable[Any], store: Any = None, *, episode: Episode | None = None,
                  budget: int = DEFAULT_BUDGET, guided: bool = True, progress: Progress | None = None,
                  replaced_types: set[Any] | None = None, search_unmatched: bool = True,
                  order: str = DEFAULT_ORDER, heuristic: str = "kb", lookup: bool = True) -> RecoveryResult:
    """Plan the recovery from a failure: the one recovery policy, for the
    supervisor and the commands alike.

    `failure` is the failure state (a State or ground fluent facts), `failed_op`
    and `diagnosis` the ground failed operation and diagnosis, `expected` the
    state the nominal plan expected right after the failed operation.

    The candidates are `episode` if given, else the episodes of `store` (an
    EpisodeStore, or None) whose key unifies with (failed_op, diagnosis), most
    specific and newest first, at most CANDIDATES of them. Each skeleton in
    turn gets the guided search's small node share, its nodes in `order`
    (ORDERS); the first plan found is the recovery. Then the complete search, which never gives up within the
    budget -- unless no episode matched and `search_unmatched` is false (the
    supervisor asks its demonstrator first, `recall recover` asks for one):
    then the result is unsolved with `matched` 0, and nothing is searched. Returns a RecoveryResult: the plan (operation texts and
    Steps), `solved_by` ("skeleton" when an episode guided it, "fallback" when
    the complete search found it), the nodes and seconds, and `unsolvable`
    with a `reason` when no recovery exists. Never raises for an unsolvable
    failure.

    `heuristic` is the searches' estimate (RecoveryProblem): "kb" (the
    default), or "ff", "add", "blind" from the ground task alone. The node
    shares and the lower bound on the cost come from the kb estimate
    whichever is chosen (it is admissible); an A* round proves its plan
    optimal only with an admissible heuristic (kb, blind). Blind has one
    round, uniform cost with the whole budget: weights on 0 change nothing."""
    t0 = time.perf_counter()
    failure_state = _facts(failure, domain)
    expected_state = _facts(expected, domain)
    if replaced_types is None:
        replaced_types = RecoveryGoal.replaced_types(failure_state, GoalVocabulary.of(domain.engine),
                                                     expected_state)
    candidates = candidate_episodes(domain, store, failed_op, diagnosis, episode) if guided else []
    matched = len(candidates)
    by_taxonomy = False
    if guided and not candidates and episode is None and store is not None:
        # no key unifies: the episodes of the failure's nearest classes, as
        # candidates that count as matched only when their skeleton leads to a plan
        from recall.kb.episodes.failure_classes import taxonomy_candidates
        from recall.kb.episodes.learning import episode_from_stored
        candidates = [(found.id, episode_from_stored(found.fop, found.fdg, found.skeleton, found.details))
                      for _, found in taxonomy_candidates(domain.engine, store, failed_op, diagnosis, CANDIDATES)]
        by_taxonomy = bool(candidates)
    if guided and not candidates and not search_unmatched:
        return RecoveryResult(time.perf_counter() - t0, reason="no stored episode matches the failure",
                              heuristic=heuristic)
    with gc_paused():
        problem = RecoveryProblem(domain, failure_state, expected_state, replaced_types, heuristic)
        h0 = problem.estimate(problem.start)
        why = problem.no_recovery()
        if why is None and h0 is None:
            # sound: the relaxation reaches a superset of what the operations can
            why = "a fact of the expected state is unreachable from the failure state even with every delete ignored"
        if why is not None:
            return RecoveryResult(time.perf_counter() - t0, guided=matched > 0, unsolvable=True, reason=why,
                                  matched=matched, heuristic=heuristic)
        if problem.reached(problem.start):
            return RecoveryResult(time.perf_counter() - t0, solved=True, guided=matched > 0, solved_by="fallback",
                                  initial_estimate=h0, optimal=True, cost=0, matched=matched, heuristic=heuristic)
        size = h0 if heuristic == "kb" else problem.kb_estimate(problem.start)
        admissible = heuristic in ADMISSIBLE
        expanded = generated = 0
        path = None
        solved_by = None
        eid = None
        reuse = None
        proved = False                  # an A* round (weight 1) found the plan
        lower = size or 0               # a lower bound on the cost of any recovery
        t_search = time.perf_counter()
        warnings: list[str] = []
        tried: list[int] = []
        # several faults at once, more than a skeleton is about: where the
        # estimate knows nothing of assemblies, the skeleton composed over
        # them; the kb's estimate leads the complete search to the shortest
        # recovery at once, which neither the skeleton alone nor one composed
        # over the faults (one after the other) need find
        others = co_diagnoses(domain.engine, failure_state, failed_op, diagnosis) \
            if candidates and not by_taxonomy else []
        to_try = [] if others and heuristic == "kb" else candidates
        first = first_order(domain.engine, failure_state, [diagnosis, *others]) if others and to_try else None
        for cid, variants in _bound_candidates(domain.engine, to_try, failed_op,
                                               None if by_taxonomy else diagnosis, others, first):
            walkers = []
            for bound in variants:
                unknown = unknown_classes(domain, bound)
                if unknown:
                    warning = (f"episode {cid if cid is not None else '(given)'}: its skeleton names "
                               f"{', '.join(unknown)}, which no operator of the kb abstracts to (a store from "
                               f"an older kb?): skipped")
                    if warning not in warnings:
                        warnings.append(warning)
                    continue
                length = skeleton_length(bound)
                share = guided_share(order, size, length, budget)
                walkers.append((length, share, SkeletonSearch(problem, bound, failure_state, share, order=order)))
            if walkers and cid is not None:
                tried.append(cid)
            # the skeleton alone first, its lookup and then its guided search
            # (with an informed estimate the search finds the shortest plan a
            # composed skeleton's lookup may not), then each composed one
            for i, (length, share, walker) in enumerate(walkers):
                if lookup:
                    # the lookup may spend at most the guided search's share: where
                    # the skeleton does not fit, the two together cost at most twice it
                    found, n = SkeletonLookup(walker, lookup_budget(length), limit=share).run()
                    expanded += n
                    if found is not None and i > 0:
                        # a composed skeleton's: the lookups of the other orders
                        # too (milliseconds each), the cheapest plan kept -- one
                        # fault's recovery first may redo what the other's undid
                        found, n = _cheapest_lookup(problem, found, walkers[i + 1:])
                        expanded += n
                    if found is not None:
                        path, solved_by, eid, reuse = found, "skeleton", cid, "lookup"
                        break
                found, n, m = walker.run(progress)
                expanded += n
                generated += m
                if found is not None:
                    path, solved_by, eid, reuse = found, "skeleton", cid, "search"
                    break
            if path is not None:
                break
        if by_taxonomy and path is not None:
            matched = len(candidates)       # a sibling's skeleton led to the plan
        elif by_taxonomy:
            # no sibling's skeleton fits: the failure is as unmatched as before
            if not search_unmatched:
                return RecoveryResult(time.perf_counter() - t0, expanded=expanded, generated=generated,
                                      warnings=warnings, reason="no stored episode matches the failure (the "
                                      "nearest classes' episodes do not fit)", initial_estimate=h0,
                                      heuristic=heuristic, tried=tried)
        if path is None:
            # A* first (optimal with the admissible estimate); on a wide plateau
            # of equal estimates, weighted A* with growing weights
            left = max(1, budget - expanded)
            for weight, share in (((1.0, 1.0),) if heuristic == "blind" else FALLBACK):
                r = best_first(problem.task, problem.start, problem.reached, problem.estimate, weight=weight,
                               max_expansions=max(1, min(left, int(share * budget) if share is not None
                                                         else A_STAR_NODES[0] + A_STAR_NODES[1] * int(size or 0))),
                               progress=_tagged(progress, "fallback"))
                expanded += r.expanded
                generated += r.generated
                left -= r.expanded
                if r.lower_bound is not None and admissible:
                    lower = max(lower, r.lower_bound)
                if r.solved:
                    path, solved_by, proved = r.path, "fallback", weight == 1.0 and admissible
                    break
                if left <= 0:
                    break
        # the end of the last search: the collection the search's garbage
        # triggers once the collector is back on is not the search's
        searching = time.perf_counter() - t_search
    seconds = time.perf_counter() - t0
    if path is None:
        return RecoveryResult(seconds, expanded=expanded, generated=generated, guided=matched > 0, warnings=warnings,
                              reason=f"no plan within the budget of {budget} nodes", initial_estimate=h0,
                              search_seconds=searching, matched=matched, heuristic=heuristic, tried=tried)
    steps = [step_of(problem.task.ops[k]) for k in path]
    cost = sum(problem.task.ops[k].cost for k in path)
    # optimal when A* with an admissible estimate found it, or when its cost
    # meets a lower bound: the kb's initial estimate, or the least f an A*
    # round with an admissible estimate left open
    optimal = proved or cost <= lower
    return RecoveryResult(seconds, plan=[s.text() for s in steps], steps=steps, expanded=expanded,
                          generated=generated, solved=True, guided=matched > 0, solved_by=solved_by, episode=eid,
                          warnings=warnings,
                          initial_estimate=h0, search_seconds=searching, optimal=optimal, cost=cost, matched=matched,
                          heuristic=heuristic, reuse=reuse, tried=tried,
                          retrieved_by=("taxonomy" if by_taxonomy else "key") if solved_by == "skeleton" else None)


def _cheapest_lookup(problem: RecoveryProblem, found: list[int],
                     walkers: list[tuple[int, int, SkeletonSearch]]) -> tuple[list[int], int]:
    """The cheapest of `found` and the plans the lookups of `walkers` find,
    and the states those lookups visited."""
    def cost(path: list[int]) -> int:
        return sum(problem.task.ops[k].cost for k in path)
    visited = 0
    for length, share, walker in walkers:
        other, n = SkeletonLookup(walker, lookup_budget(length), limit=share).run()
        visited += n
        if other is not None and cost(other) < cost(found):
            found = other
    return found, visited


def _bound_candidates(engine: Engine, candidates: list[tuple[int | None, Episode]], failed_op: Any,
                      diagnosis: Any, others: list[Any],
                      first: list[int] | None = None) -> Iterable[tuple[int | None, list[Episode]]]:
    """Each candidate's skeleton bound to this failure: the skeleton alone,
    then, where other faults of the diagnosis' kind hold too
    (kb.episodes.composition), the skeleton composed over all of them, in
    each order tried (`first`: the kb's order of the diagnosis and the
    others, by position)."""
    for cid, candidate in candidates:
        bound = instantiate(engine, candidate, failed_op, diagnosis)
        if bound is None:
            continue
        extra = [(i, b) for i, b in enumerate((instantiate(engine, candidate, failed_op, d) for d in others), 1)
                 if b is not None]
        kept = [0, *(i for i, _ in extra)]
        order = [kept.index(i) for i in first or () if i in kept] or None
        composed = [compose(faults) for faults in orders([bound, *(b for _, b in extra)], order)] if extra else []
        yield cid, [bound, *(c for c in composed if c is not None)]


def unknown_classes(domain: Domain, episode: Episode) -> list[str]:
    """The abstract operations of the skeleton that no operator of the domain
    abstracts to (nil, logistics, is always known): a skeleton learned with
    another kb cannot be followed."""
    known = set(operator_classes(domain).values()) | {"nil"}
    ops = [op for item in episode.skeleton for op in (item.ops if isinstance(item, Cluster) else [item.op])]
    return sorted({class_of(op) for op in ops} - known)


def skeleton_length(episode: Episode) -> int:
    """The steps of the learned plan the skeleton stands for (each cluster
    as many times as it was repeated)."""
    return sum(len(item.ops) * item.repetitions if isinstance(item, Cluster) else 1 for item in episode.skeleton)


def guided_share(order: str, h0: float | None, length: int, budget: int) -> int:
    """The nodes the guided search gets before the complete search takes
    over, at most a quarter of the budget. Under the f order the estimate
    leads, and where the skeleton fits the search expands about as many
    nodes as the plan is long (GUIDED_NODES, by the initial estimate); under
    the paper order the skeleton leads and the estimate only breaks ties, so
    the share grows with the square of the skeleton's length (PAPER_NODES):
    each step may be preceded by logistics the skeleton leaves open."""
    if order == "paper":
        share = PAPER_NODES[0] + PAPER_NODES[1] * length * length
    else:
        share = GUIDED_NODES[0] + GUIDED_NODES[1] * int(h0 or 0)
    return min(share, max(1, budget // 4))


def candidate_episodes(domain: Domain, store: Any, failed_op: Any, diagnosis: Any,
                       episode: Episode | None = None) -> list[tuple[int | None, Episode]]:
    """(store id, episode) of the skeletons to try: `episode` alone if given,
    else the stored episodes that match the failure (EpisodeStore.matching)."""
    if episode is not None:
        return [(None, episode)]
    if store is None:
        return []
    from recall.kb.episodes.learning import episode_from_stored
    return [(found.id, episode_from_stored(found.fop, found.fdg, found.skeleton, found.details))
            for found in store.matching(domain.engine, failed_op, diagnosis, limit=CANDIDATES)]


def _tagged(progress: Progress | None, what: str) -> Progress | None:
    if progress is None:
        return None
    return lambda info: progress(dict(info, search=what))


def no_recovery(domain: Domain, situation: Situation) -> str | None:
    """Why no recovery of the situation exists, or None when one may."""
    with gc_paused():
        return RecoveryProblem(domain, situation.failure, situation.expected,
                               goal_of(situation, domain)).no_recovery()
