"""Logarithmic clustering of repeated patterns in an abstract plan (§3.4).

Two runs of abstract operations are the same pattern when (a) the names and
order of the operations are the same, (b) the variables of the indexing key
are the same and play the same role, and (c) the other variables correspond
one to one, role for role. A pattern repeated R times becomes at least
K = log2 R clusters:

1. one cluster holds all repetitions, with the features common to them;
2. while there are fewer than K clusters, each cluster is split: the
   feature (or features) present in the longest consecutive run of its
   repetitions defines a new cluster for that run, and the rest of the
   cluster before and after it become clusters too.

A skeleton is a list of `Step`s and `Cluster`s; as a term (Fig. 7) a step is
`[AbstractOp, Features]` and a cluster `[[AbstractOp, ...], Features]`.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from recall.lang.terms import Struct, Var, copy_term, deref, mklist, substitute, to_list, variables_of


@dataclass
class Step:
    op: Any                         # abstract operation, e.g. assemble(O, C)
    features: list[Any] = field(default_factory=list)
    optional: bool = False          # may be skipped: a composed skeleton's (kb.episodes.composition), never stored

    def to_term(self) -> Any:
        return mklist([self.op, mklist(self.features)])


@dataclass
class Cluster:
    ops: list[Any]                  # the pattern, its own variables apart from the key's
    features: list[Any]
    repetitions: int = 1            # how many times it occurred in the learned plan

    def to_term(self) -> Any:
        return mklist([mklist(self.ops), mklist(self.features)])


Item = Step | Cluster


def skeleton_term(items: Sequence[Item]) -> Any:
    return mklist([item.to_term() for item in items])


def skeleton_from_term(term: Any) -> list[Item]:
    out: list[Item] = []
    for entry in to_list(term) or []:
        first, feats = to_list(entry)
        features = to_list(feats) or []
        if _is_list_term(first):
            out.append(Cluster(to_list(first), features))
        else:
            out.append(Step(first, features))
    return out


def _is_list_term(t: Any) -> bool:
    t = deref(t)
    return type(t) is Struct and t.name == "." and len(t.args) == 2


# ---------------------------------------------------------------------------
# Pattern equality.

def same_pattern(a: Sequence[Step], b: Sequence[Step], key_vars: set[int]) -> bool:
    if len(a) != len(b):
        return False
    forward: dict[int, int] = {}
    backward: dict[int, int] = {}
    stack = [(x.op, y.op) for x, y in zip(a, b)]
    while stack:
        x, y = stack.pop()
        x, y = deref(x), deref(y)
        if type(x) is Var or type(y) is Var:
            if type(x) is not Var or type(y) is not Var:
                return False
            xk, yk = id(x) in key_vars, id(y) in key_vars
            if xk or yk:                                  # (b) key entities: same, same role
                if x is not y:
                    return False
                continue
            if forward.setdefault(id(x), id(y)) != id(y):  # (c) one to one
                return False
            if backward.setdefault(id(y), id(x)) != id(x):
                return False
            continue
        if type(x) is Struct:                             # (a) same names, same order
            if type(y) is not Struct or x.name != y.name or len(x.args) != len(y.args):
                return False
            stack.extend(zip(x.args, y.args))
        elif type(x) is not type(y) or (x is not y and x != y):
            return False
    return True


def find_runs(steps: Sequence[Step], key_vars: set[int]) -> list[tuple[int, int, int]]:
    """Maximal runs of consecutive repetitions: (start, pattern length, repetitions),
    chosen left to right, each covering as many steps as it can."""
    runs = []
    i, n = 0, len(steps)
    while i < n:
        best = None
        for length in range(1, (n - i) // 2 + 1):
            reps = 1
            while i + (reps + 1) * length <= n and same_pattern(
                    steps[i:i + length], steps[i + reps * length:i + (reps + 1) * length], key_vars):
                reps += 1
            if reps >= 2 and (best is None or reps * length > best[1] * best[2]):
                best = (i, length, reps)
        if best is not None:
            runs.append(best)
            i += best[1] * best[2]
        else:
            i += 1
    return runs


# ---------------------------------------------------------------------------
# Features of a repetition, renamed onto the first repetition's variables.

def _rename_map(rep: Sequence[Step], base: Sequence[Step], key_vars: set[int]) -> dict[int, Var]:
    mapping: dict[int, Var] = {}
    for x, y in zip(rep, base):
        for vx, vy in zip(variables_of(x.op), variables_of(y.op)):
            if id(vx) not in key_vars:
                mapping[id(vx)] = vy
    return mapping




def _feature_keys(features: list[Any]) -> list[str]:
    from recall.lang.writer import writeq
    return [writeq(f) for f in features]


def log_clusters(repetitions: list[list[Any]], minimum: float) -> list[tuple[int, int]]:
    """Split repetitions (each a list of feature texts) into at least `minimum`
    clusters of consecutive repetitions, the paper's way. Returns (start, end)."""
    clusters = [(0, len(repetitions))]
    while len(clusters) < minimum:
        split: list[tuple[int, int]] = []
        progressed = False
        for start, end in clusters:
            if end - start <= 1:
                split.append((start, end))
                continue
            run = _longest_feature_run(repetitions, start, end)
            if run is None or run == (start, end):
                mid = (start + end) // 2          # nothing tells them apart: halve
                run = (start, mid)
            s, e = run
            for part in ((start, s), (s, e), (e, end)):
                if part[1] > part[0]:
                    split.append(part)
            progressed = True
        clusters = split
        if not progressed:
            break
    return clusters


def _longest_feature_run(reps: list[list[Any]], start: int, end: int) -> tuple[int, int] | None:
    """The longest run of consecutive repetitions sharing a feature that not
    all of [start, end) share (those define the cluster already)."""
    common = set(reps[start]).intersection(*map(set, reps[start:end]))
    best: tuple[int, int] | None = None
    candidates = sorted(set().union(*map(set, reps[start:end])) - common)
    for feature in candidates:
        i = start
        while i < end:
            if feature in reps[i]:
                j = i
                while j < end and feature in reps[j]:
                    j += 1
                if best is None or j - i > best[1] - best[0]:
                    best = (i, j)
                i = j
            else:
                i += 1
    return best


def cluster(steps: Sequence[Step], key_vars: set[int]) -> list[Item]:
    """The skeleton of an abstract plan: repeated patterns become clusters."""
    out: list[Item] = []
    i = 0
    for start, length, reps in find_runs(steps, key_vars) + [(len(steps), 0, 0)]:
        out.extend(steps[i:start])
        if not reps:
            break
        blocks = [list(steps[start + k * length:start + (k + 1) * length]) for k in range(reps)]
        base = blocks[0]
        renamed = []
        for block in blocks:
            mapping = _rename_map(block, base, key_vars)
            feats = [substitute(f, mapping) for step in block for f in step.features]
            renamed.append(feats)
        texts = [_feature_keys(f) for f in renamed]
        for s, e in log_clusters(texts, math.log2(reps)):
            common_texts = set(texts[s]).intersection(*map(set, texts[s:e]))
            feats, seen = [], set()
            for f, t in zip(renamed[s], texts[s]):
                if t in common_texts and t not in seen:
                    seen.add(t)
                    feats.append(f)
            ops = [step.op for step in base]
            fresh = copy_term(Struct("c", (mklist(ops), mklist(feats))), _keep_keys(ops, feats, key_vars))
            out.append(Cluster(to_list(fresh.args[0]), to_list(fresh.args[1]), e - s))
        i = start + length * reps
    return out


def _keep_keys(ops: list[Any], feats: list[Any], key_vars: set[int]) -> dict[int, Var]:
    """A copy_term mapping that keeps key variables and renames the rest."""
    keep: dict[int, Var] = {}
    for t in ops + feats:
        for v in variables_of(t):
            if id(v) in key_vars:
                keep[id(v)] = v
    return keep
