"""Reuse as a lookup: a retrieved skeleton instantiated step by step, no search.

Where a skeleton fits, the recovery is its steps with values for their
variables and the logistics between them (tools, putting down what the
gripper holds). The lookup walks the skeleton depth first:

  * at each step it looks for the ground operations of the step's class
    whose abstraction matches it (as the guided search does), in the state
    itself, or after the fewest logistics operations that make one possible
    (a breadth-first bridge over the nil-class operators relevant to the
    step, at most BRIDGE_DEPTH of them);
  * it drops a candidate from which the rest of the skeleton, as bound,
    cannot lead to the goal by what its steps and the logistics may add and
    delete at all (`dead`: a required fact nothing left adds, a fact past
    the expected state nothing left takes away, a step left that no
    operation can take);
  * it commits to the binding the features single out -- the candidates
    ranked by the share of the step's features that hold, then by not
    skipping what the skeleton says, then by the shorter bridge -- and backs
    up to the next candidate when a choice leads nowhere;
  * when the skeleton is done, a last bridge (any logistics) reaches the
    expected state, which the domain's own goal test checks.

No heuristic is evaluated: what orders the choices is the episode alone.
The walk is bounded (`budget` states, bridges included, plus PER_STEP for
each step of the longest plan it has made: a walk that gets on earns the
states its backtracking may spend, one that does not stops early, and never
more than `limit`); when it runs out or
the skeleton does not lead to the goal, it returns None and the guided
search and then the complete search take over (kb.episodes.recovery).

The walker is a SkeletonSearch (kb.episodes.recovery): its memoized views of
the task -- successors by class, abstractions, relevant logistics, feature
proofs, rest keys -- are shared, so a lookup that fails leaves them warm for
the guided search.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import Any

from recall.kb.episodes.learning import class_of
from recall.kb.planning.grounding import match_ground as match
from recall.lang.terms import Struct, Var, deref, functor_key, substitute

BRIDGE_DEPTH = 3          # logistics operations before a step (get/store a tool, put down, and one more)
LOOKUP_NODES = (100, 10)  # the walk's states: 100 + 10 x the skeleton's length
PER_STEP = 20             # ... + 20 for each step of the longest plan made so far


class _Exhausted(Exception):
    """The walk's budget ran out."""


class SkeletonLookup:
    """One lookup of one instantiated skeleton over one recovery problem."""

    def __init__(self, walker: Any, budget: int, limit: int | None = None) -> None:
        self.walker = walker
        self.problem = walker.problem
        self.task = walker.task
        self.budget = budget
        self.limit = budget if limit is None else max(budget, limit)
        self.deepest = 0
        self.visited = 0
        self._seen: set[tuple] = set()
        # the facts of the expected state (those the task can reach)
        # the facts of the expected state about objects (those the task can
        # reach): where the expected state keeps a spare, the pallet it sits in
        goal = self.problem.goal
        objects = {f.args[0] for f in goal.expected.facts if type(f) is Struct and f.name == goal.vocab.typed}
        self.expected = 0
        for fact in goal.expected.facts:
            if type(fact) is Struct and fact.name != goal.vocab.typed and any(a in objects for a in fact.args):
                self.expected |= self.task.fact_bit(fact)
        # the facts naming no object that the expected state does not hold,
        # of the fluents it holds such facts of (assembled/3, say): a step
        # that adds one goes past the expected state, as one that undoes a
        # fact of it falls short
        kinds = {functor_key(f) for f in goal.required}
        self.beyond = 0
        for i, fact in enumerate(self.task.facts):
            if functor_key(fact) in kinds and fact not in goal.required and not (
                    type(fact) is Struct and any(a in objects for a in fact.args)):
                self.beyond |= 1 << i
        self._reserved: dict[int, tuple[tuple, frozenset]] = {}
        # what the logistics may add anywhere, and per class what its operations add
        self._nil_adds = self._nil_dels = 0
        self._by_class: dict[str, list[int]] = {}
        for k, op in enumerate(self.task.ops):
            c = walker.op_class(k)
            if c == "nil":
                self._nil_adds |= op.add
                self._nil_dels |= op.delete
            else:
                self._by_class.setdefault(c, []).append(k)
        self._reach: dict[tuple, tuple[int, int, int, int] | None] = {}     # _rest_reach's, by rest
        # per class, (argument position, value) of the operations' abstractions -> those operations
        self._by_arg: dict[str, dict[tuple[int, Any], list[int]]] = {}
        for c, ks in self._by_class.items():
            index = self._by_arg[c] = {}
            for k in ks:
                a = deref(walker.abstract(k))
                for i, arg in enumerate(a.args if type(a) is Struct else ()):
                    index.setdefault((i, deref(arg)), []).append(k)
        self._steps: dict[tuple, tuple[int, int, int, int] | None] = {}

    def run(self) -> tuple[list[int] | None, int]:
        """The plan (operation indices) or None, and the states visited."""
        problem = self.problem
        if problem.reached(problem.start):
            return [], 0
        try:
            path = self._walk(problem.start, self.walker.start, {}, [])
        except _Exhausted:
            path = None
        if path is not None:
            path = eliminate_actions(self.task, problem.start, path, problem.reached)
        return path, self.visited

    # -- the walk ------------------------------------------------------------

    def _visit(self) -> None:
        self.visited += 1
        if self.visited > min(self.limit, self.budget + PER_STEP * self.deepest):
            raise _Exhausted

    def _walk(self, bits: int, rest: tuple, subst: dict, path: list[int]) -> list[int] | None:
        self.deepest = max(self.deepest, len(path))
        self._visit()
        key = (self.task.signature(bits), self.walker.rest_key(rest, subst))
        if key in self._seen:
            return None
        self._seen.add(key)
        if self.walker.length(rest) == 0:
            # the skeleton's steps are done (what is left repeats a cluster
            # at most): logistics to the goal first, more repetitions after
            tail = self._bridge_to_goal(bits)
            if tail is not None:
                return path + tail
        for bridge, child, k, after, s2 in self._candidates(bits, rest, subst):
            step = path + bridge + [k]
            if self.problem.reached(child):
                return step
            found = self._walk(child, after, s2, step)
            if found is not None:
                return found
        return None

    def _candidates(self, bits: int, rest: tuple, subst: dict) -> Iterator[tuple]:
        """(bridge, child, operation, rest after, bindings) to try, best
        first. The bridge grows a level at a time until a level offers a
        candidate whose features all hold (or BRIDGE_DEPTH); what was
        gathered is tried in rank order (_level), then the deeper levels."""
        walker = self.walker
        heads = walker.heads(rest, subst)
        if not heads:
            return
        relevant = walker.relevant_nil({class_of(first.op) for first, _ in heads})
        level = [(bits, [])]
        seen = {self.task.signature(bits)}
        gathered: list[tuple] = []
        for depth in range(BRIDGE_DEPTH + 1):
            found = self._level(bits, level, heads, subst, depth)
            gathered.extend(found)
            best = min((c[0] for c in found), default=None)
            if depth == BRIDGE_DEPTH or (best is not None and best[:6] == (False, 0, -1.0, -1.0, False, 0)):
                # tried in rank order once a level offers the step the
                # skeleton names next (no skip), every feature holding,
                # undoing nothing the expected state holds; else the deeper
                # bridges are looked at first (a part fed may do instead of
                # the spare the expected state keeps; the tool a skipped
                # cluster needs may be a tool change away)
                gathered.sort(key=lambda c: c[0])
                for _, bridge, child, k, after, s2 in gathered:
                    yield bridge, child, k, after, s2
                gathered = []
            if depth == BRIDGE_DEPTH:
                return
            level = self._next_level(level, relevant, seen)
            if not level:
                break
        gathered.sort(key=lambda c: c[0])
        for _, bridge, child, k, after, s2 in gathered:
            yield bridge, child, k, after, s2

    def _level(self, bits: int, level: list[tuple[int, list[int]]], heads: list[tuple], subst: dict,
               depth: int) -> list[tuple]:
        """The candidates the states of one bridge level offer, each with its
        rank: first those that undo no fact of the expected state that held
        before the step (its bridge included) -- a spare the expected state
        keeps where it is is not the one to take; then the share of the
        step's features that hold (higher first), and of the next step's
        right after it (_ahead); a step the skeleton
        requires before a repetition it only allows; the earlier head (not
        skipping); the shorter bridge. A repetition binds other entities,
        whose relations to the rest differ in part: its features rank it,
        they do not rule it out."""
        walker = self.walker
        groups: dict[tuple[int, int], list[tuple]] = {}
        for state, bridge in level:
            by_class, _ = walker.offered(state)
            for h, (first, after) in enumerate(heads):
                for k, child in by_class.get(class_of(first.op), ()):
                    s2 = match(first.op, walker.abstract(k), subst)
                    if s2 is not None:
                        groups.setdefault((h, id(first)), []).append((first, state, bridge, child, k, after, s2))
        out = []
        for (h, _), group in groups.items():
            for first, state, bridge, child, k, after, s2 in group:
                choice = len(group) > 1 or first.repeat
                if choice:
                    # a choice to make: the features make it (a lone
                    # candidate is taken as it is, its proofs saved)
                    v, t = walker.score(0, 0, first, s2, state)
                    similarity = v / t if t else 1.0
                else:
                    similarity = 1.0
                if self.dead(child, after, s2):
                    continue            # the rest cannot lead to the goal from the child
                undone = ((bits & self.expected & ~child).bit_count()
                          + (self.task.ops[k].add & self.beyond & ~bits).bit_count())
                taken = self._takes_reserved(first, subst, s2, after)
                out.append([taken, undone, -similarity, -1.0 if choice else -1.5, first.repeat, h, depth, len(out),
                            bridge, child, k, after, s2])
        # the look-ahead decides among the candidates tied at the front on
        # all before it (it costs a successor set per candidate): a tie -1.0
        # is looked ahead, -1.5 marks a lone candidate (no choice to make)
        if out:
            front = min(c[:3] for c in out)
            tied = [c for c in out if c[:3] == front and c[3] == -1.0]
            for c in tied if len(tied) > 1 else ():
                c[3] = -self._ahead(c[9], c[11], c[12])
            for c in out:
                c[3] = max(c[3], -1.0)
        return [(tuple(c[:8]), *c[8:]) for c in out]

    def _takes_reserved(self, first: Any, subst: dict, s2: dict, rest: tuple) -> bool:
        """Whether the step binds a variable to an entity a later step of the
        rest names already (the failed operation's slot, the part the key
        keeps for the last step): that entity is the later step's."""
        new = [s2[v] for v in s2 if v not in subst]
        if not new:
            return False
        hit = self._reserved.get(id(rest))
        if hit is None or hit[0] is not rest:
            names = frozenset(c for e in rest if e.kind == "step" for c in _constants(e.op))
            hit = self._reserved[id(rest)] = (rest, names)
        return any(deref(v) in hit[1] for v in new)

    def _ahead(self, bits: int, rest: tuple, subst: dict) -> float:
        """The best share of features the rest's next step can have right
        after this one, with no bridge, taking nothing a later step names (0
        when it cannot follow at once; 1 when the rest begins with a cluster
        or ends): a pick is judged by the assembly it allows -- a part that
        fits only a slot the skeleton keeps for later, or only one the
        expected state leaves empty, is not the one to pick now."""
        if not rest or rest[0].kind != "step":
            return 1.0
        nxt = rest[0]
        walker = self.walker
        best = 0.0
        by_class, _ = walker.offered(bits)
        for k, _child in by_class.get(class_of(nxt.op), ()):
            s3 = match(nxt.op, walker.abstract(k), subst)
            if s3 is None or self._takes_reserved(nxt, subst, s3, rest[1:]):
                continue
            if self.task.ops[k].add & self.beyond & ~bits:
                continue
            v, t = walker.score(0, 0, nxt, s3, bits)
            best = max(best, v / t if t else 1.0)
            if best == 1.0:
                break
        return best

    def dead(self, bits: int, rest: tuple, subst: dict) -> bool:
        """Whether following the rest (as bound) cannot reach the goal from
        the state, by what the rest's steps and the logistics may add and
        delete at all (deletes and orders ignored, so never a state that
        could): a fact the goal requires is missing that nothing left adds;
        a fact past the expected state holds that nothing left deletes (a
        component put on that no step left takes off); a step the rest
        requires cannot be taken -- no operation of the task is of its
        shape as bound (an object picked that no slot the next step names
        takes), or every one needs a fact that is missing and nothing left
        adds, or one that holds and nothing left deletes (a slot a later
        step names already filled)."""
        reach = self._rest_reach(rest, subst)
        if reach is None:
            return True
        adds, dels, needs, forbids = reach
        return bool(self.problem.required & ~bits & ~adds or self.beyond & bits & ~dels
                    or needs & ~bits & ~adds or forbids & bits & ~dels)

    def _rest_reach(self, rest: tuple, subst: dict) -> tuple[int, int, int, int] | None:
        """(what the rest's steps and the logistics may add, and delete; what
        a step it requires needs, and needs absent, whichever operation takes
        it), or None when a step it requires matches no operation."""
        # a rest's key is its steps' shapes: the same step optional or not differs here
        key = (self.walker.rest_key(rest, subst), tuple(e.optional for e in rest))
        if key in self._reach:
            return self._reach[key]
        adds, dels, needs, forbids = self._nil_adds, self._nil_dels, 0, 0
        hit: tuple[int, int, int, int] | None = None
        for entry in rest:
            if entry.kind == "cluster":
                for op in self.walker.clusters[entry.cluster].ops:
                    step = self._step(op, {})
                    if step is not None:
                        adds, dels = adds | step[0], dels | step[1]
                continue
            step = self._step(entry.op, subst)
            if step is None:
                if not entry.optional:
                    break
                continue
            adds, dels = adds | step[0], dels | step[1]
            if not entry.optional:
                needs, forbids = needs | step[2], forbids | step[3]
        else:
            hit = (adds, dels, needs, forbids)
        self._reach[key] = hit
        return hit

    def _step(self, op: Any, subst: dict) -> tuple[int, int, int, int] | None:
        """What the ground operations one abstract step may stand for (as
        bound) add and delete (any of them), need and need absent (all of
        them); None when none is of its shape."""
        key = (class_of(op), self.walker._op_shape(op, subst))
        if key in self._steps:
            return self._steps[key]
        walker = self.walker
        ks = self._by_class.get(key[0], ())
        term = deref(substitute(op, subst))
        index = self._by_arg.get(key[0], {})
        for i, arg in enumerate(term.args if type(term) is Struct else ()):
            arg = deref(arg)
            if type(arg) is not Var:
                narrower = index.get((i, arg), ())
                if len(narrower) < len(ks):
                    ks = narrower
        hit = None
        for k in ks:
            if match(op, walker.abstract(k), subst) is not None:
                g = self.task.ops[k]
                hit = (g.add, g.delete, g.pre, g.neg) if hit is None else (
                    hit[0] | g.add, hit[1] | g.delete, hit[2] & g.pre, hit[3] & g.neg)
        self._steps[key] = hit
        return hit

    def _next_level(self, level: list[tuple[int, list[int]]], relevant: set[str] | None,
                    seen: set) -> list[tuple[int, list[int]]]:
        """The states one logistics operation further (each signature once)."""
        out = []
        for state, bridge in level:
            self._visit()
            _, nil = self.walker.offered(state)
            for k, child, name in nil:
                if relevant is not None and name not in relevant:
                    continue
                sig = self.task.child_signature(state, k, child)
                if sig in seen:
                    continue
                seen.add(sig)
                out.append((child, bridge + [k]))
        return out

    def _bridge_to_goal(self, bits: int) -> list[int] | None:
        """The fewest logistics operations (any) from the state to the goal."""
        level = [(bits, [])]
        seen = {self.task.signature(bits)}
        for _ in range(BRIDGE_DEPTH + 1):
            for state, bridge in level:
                if self.problem.reached(state):
                    return bridge
            level = self._next_level(level, None, seen)
            if not level:
                return None
        return None


def _constants(term: Any) -> Iterator[Any]:
    term = deref(term)
    if type(term) is Struct:
        for a in term.args:
            yield from _constants(a)
    elif type(term) is not Var:
        yield term


def eliminate_actions(task: Any, start: int, path: list[int], reached: Any) -> list[int]:
    """The plan with the operations it does not need taken out (greedy action
    elimination): an operation is dropped, with those after it that no longer
    apply, when what is left still reaches the goal. A bridge the walk built
    for a choice it later undid, a tool fetched twice, go; the plan stays
    valid, since every kept operation is applied in turn."""
    i = 0
    while i < len(path):
        kept = _without(task, start, path, i, reached)
        if kept is not None:
            path = kept
        else:
            i += 1
    return path


def _without(task: Any, start: int, path: list[int], i: int, reached: Any) -> list[int] | None:
    bits = start
    kept = []
    for j, k in enumerate(path):
        if j == i:
            continue
        op = task.ops[k]
        if op.applicable(bits):
            bits = (bits & ~op.delete) | op.add
            kept.append(k)
    return kept if reached(bits) else None


def lookup_budget(length: int) -> int:
    """The states a lookup may visit for a skeleton of `length` steps."""
    return LOOKUP_NODES[0] + LOOKUP_NODES[1] * length
