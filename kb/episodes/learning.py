"""Learning a failure-recovery episode from a demonstration (§3).

  validate -> generalize (kb.episodes.generalize) -> abstract (the Fig. 6 taxonomy,
  abstract_operation/2 in op_taxonomy.kb) -> features (feature/2 in
  features.kb) -> logarithmic clustering (kb.episodes.clustering) -> an Episode,
  stored as failure_recovery_episode(FOp, FDg, Skeleton) plus details.

Key entities are the objects and components of the key: the arguments of the
failed operation's abstraction and the diagnosis' variables that the plan
also uses. A feature relates a plan entity outside the key to a key entity,
or to a value that an info fact ties to one (the part type of the defective
component, say).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from recall.kb.episodes.clustering import Cluster, Item, Step, cluster, skeleton_from_term, skeleton_term
from recall.kb.episodes.generalize import DemonstrationError, Generalized, generalize
from recall.kb.episodes.situations import RecoveryGoal, Situation
from recall.kb.operators import facts_of, translate
from recall.kb.planning.estimates import fluent_for
from recall.kb.planning.planner import Domain
from recall.kb.state import State
from recall.lang import Engine, writeq
from recall.lang.terms import (
    NIL,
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
from recall.lang.writer import Writer

EPISODE_KB = ("diagnoses.kb", "features.kb")   # loaded after the shipped kb by learn/recover


@dataclass
class Episode:
    fop: Any
    fdg: Any
    skeleton: list[Item]
    generalized: Generalized | None = None
    info: list[Any] = field(default_factory=list)        # key-related general static facts
    names: dict[int, str] = field(default_factory=dict)  # variable names for printing

    def term(self) -> Any:
        return Struct("failure_recovery_episode", (self.fop, self.fdg, skeleton_term(self.skeleton)))

    def details(self) -> Any:
        g = self.generalized
        plan = mklist(g.plan) if g else NIL
        init = mklist(g.initial) if g else NIL
        return Struct("details", (mklist(self.info), plan, init))


def abstraction(engine: Engine, op: Any) -> Any:
    """The abstract operation of `op`, sharing the variables of `op`; `nil`
    for logistics. (The proof may bind op's variables to the taxonomy's; the
    answer is mapped back onto op's own.)"""
    a = Var()
    for _ in engine.run(Struct("abstract_operation", (op, a))):
        pair = resolve(Struct("p", (op, a)))
        back: dict[int, Any] = {}
        _align(pair.args[0], op, back)
        return substitute(pair.args[1], back)
    raise ValueError(f"no abstraction of {writeq(op)} in the operator taxonomy")


def _align(resolved: Any, original: Any, back: dict[int, Any]) -> None:
    r, o = deref(resolved), original      # the original as written: its bindings are the proof's
    if type(r) is Var and type(o) is Var:
        back[id(r)] = o
    elif type(r) is Struct and type(o) is Struct:
        for x, y in zip(r.args, o.args):
            _align(x, y, back)




def class_of(abstract: Any) -> str:
    a = deref(abstract)
    return a.name if type(a) in (Struct, Atom) else str(a)


def check_demonstration(domain: Domain, situation: Situation, plan: list[Any]) -> State:
    """Every step applicable from the failure state, the recovery goal reached."""
    run = domain.replay(situation.failure, plan)
    if not run.ok:
        raise DemonstrationError(run.failed_at + 1, resolve(run.failed_op), run.check.message)
    state = run.state
    if not RecoveryGoal.of(domain, situation).reached(state):
        raise DemonstrationError(len(plan), resolve(plan[-1]) if plan else Atom("[]"),
                                 "the plan does not reach the state the nominal plan expected "
                                 "after the failed operation")
    return state


def learn(domain: Domain, situation: Situation, plan: list[Any] | None = None) -> Episode:
    e = domain.engine
    plan = plan if plan is not None else situation.demonstration
    if not plan:
        raise DemonstrationError(0, Atom("[]"), "no demonstration to learn from")
    check_demonstration(domain, situation, plan)
    g = generalize(domain, situation, plan)
    key_vars = g.key_vars
    steps_abs: list[tuple[Any, Any, State]] = []
    state = situation.failure
    for conc, gen in zip(g.concrete, g.plan):
        ag = abstraction(e, gen)
        if class_of(ag) != "nil":
            steps_abs.append((abstraction(e, conc), ag, state))
        state = domain.apply(state, domain.check_step(state, conc)[1])
    plan_vars = {id(v) for _, ag, _ in steps_abs for v in variables_of(ag)}
    fop_abs = abstraction(e, g.fop)
    entities = {id(v) for v in variables_of(fop_abs)}
    entities |= {id(v) for v in variables_of(g.fdg) if id(v) in plan_vars}
    info = [f for f in g.info if any(id(v) in entities for v in variables_of(f))]
    related: dict[int, Var] = {}
    value_types = _feature_value_types(e)
    for f in info:
        for v in _typed_vars(e, f, value_types):
            if id(v) not in plan_vars:
                related[id(v)] = v
    for v in variables_of(Struct("k", (g.fop, g.fdg))):
        if id(v) in entities:
            related[id(v)] = v
    definitions = feature_definitions(e)
    steps: list[Step] = []
    for conc_abs, gen_abs, before in steps_abs:
        feats: list[Any] = []
        for c, v in _pairs(conc_abs, gen_abs):
            if id(v) in key_vars:
                continue
            for state in (situation.failure, before):
                feats.extend(entity_features(domain, definitions, state, c, v, g, related))
        steps.append(Step(gen_abs, _dedup(feats)))
    skeleton = cluster(steps, key_vars)
    episode = Episode(g.fop, g.fdg, skeleton, g, info)
    episode.names = variable_names(episode, situation, fluent_for(domain.engine, "rep"))
    return episode


def _feature_value_types(engine: Engine) -> set[str]:
    return {writeq(t) for (t,) in facts_of(engine, "feature_value_type", None)}


def _typed_vars(engine: Engine, fact: Any, types: set[str]) -> list[Var]:
    """Variables of a general static fact at the argument positions whose
    static/1 type is one of `types`."""
    fact = deref(fact)
    if type(fact) is not Struct or not types or ("static", 1) not in engine.preds:
        return []
    sig = Var()
    goal = Struct("static", (sig,))
    out: list[Var] = []
    for _ in engine.run(goal):
        s = resolve(sig)
        if type(s) is Struct and s.name == fact.name and len(s.args) == len(fact.args):
            for t, a in zip(s.args, fact.args):
                a = deref(a)
                if type(a) is Var and writeq(t) in types:
                    out.append(a)
            break
    return out


def _pairs(conc: Any, gen: Any) -> list[tuple[Any, Var]]:
    out = []
    c, g = deref(conc), deref(gen)
    if type(g) is Var:
        return [(c, g)]
    if type(c) is Struct and type(g) is Struct:
        for a, b in zip(c.args, g.args):
            out.extend(_pairs(a, b))
    return out


def _dedup(terms: list[Any]) -> list[Any]:
    seen, out = set(), []
    for t in terms:
        k = writeq(t)
        if k not in seen:
            seen.add(k)
            out.append(t)
    return out


def feature_definitions(engine: Engine) -> list[tuple[Any, Any]]:
    """Every feature/2 clause, as (Feature, Condition) with shared variables."""
    if ("feature", 2) not in engine.preds:
        return []
    f, c = Var(), Var()
    out = []
    for _ in engine.run(Struct("feature", (f, c))):
        pair = copy_term(resolve(Struct("p", (f, c))))
        out.append((pair.args[0], pair.args[1]))
    return out


def entity_features(domain: Domain, definitions: list[tuple[Any, Any]], state: State, const: Any,
                    var: Var, g: Generalized, related: dict[int, Var]) -> list[Any]:
    """Features of the plan entity `const` (general variable `var`)."""
    e = domain.engine
    out = []
    for feature, cond in definitions:
        feature, cond = copy_term(Struct("p", (feature, cond))).args
        if type(feature) is not Struct or len(feature.args) != 2:
            continue
        mark = len(e.trail)
        if not e.unify(feature.args[0], const):
            e.undo_to(mark)
            continue
        try:
            with e.overlay(state):
                values = [resolve(feature.args[1]) for _ in e.run(translate(cond))]
        finally:
            e.undo_to(mark)
        for k in values:
            for kv in g.var_of.get(k, []):
                if id(kv) in related and kv is not var:
                    out.append(Struct(feature.name, (var, kv)))
                    break
    return out


class ReadRecorder:
    """The fluent overlay of a proof that notes which fluents (name, arity) it
    asks for: a proof depends on the state only through their facts, so its
    answer holds in every state that has the same facts of them."""

    def __init__(self, state: State) -> None:
        self.state = state
        self.read: set[tuple[str, int]] = set()

    def match(self, goal: Any) -> Any:
        self.read.add(functor_key(goal))
        return self.state.match(goal)


def feature_holds(domain: Domain, definitions: list[tuple[Any, Any]], state: State | ReadRecorder,
                  feature: Any) -> bool:
    """Whether an instantiated feature holds in `state` (recovery similarity)."""
    feature = resolve(feature)
    if variables_of(feature):
        return False
    e = domain.engine
    for fdef, cond in definitions:
        fdef, cond = copy_term(Struct("p", (fdef, cond))).args
        mark = len(e.trail)
        try:
            if e.unify(fdef, feature):
                with e.overlay(state):
                    if e.once(translate(cond)):
                        return True
        finally:
            e.undo_to(mark)
    return False


# ---------------------------------------------------------------------------
# Names for printing: key variables after their role in the training case
# (a component C1's object is Obj_c1), the others _10, _20, ... as Fig. 7 shows them.

def variable_names(episode: Episode, situation: Situation | None, rep: str | None = None) -> dict[int, str]:
    names: dict[int, str] = {}
    used: set[str] = set()
    g = episode.generalized
    const_of: dict[int, Any] = {}
    if g is not None:
        for c, vs in g.var_of.items():
            for v in vs:
                const_of.setdefault(id(v), c)
    represents: dict[Any, str] = {}
    if situation is not None and rep is not None:
        for f in situation.failure.facts | situation.expected.facts:
            if type(f) is Struct and f.name == rep:
                represents[f.args[1]] = f.args[0].name
    for v in variables_of(Struct("k", (episode.fop, episode.fdg))):
        c = const_of.get(id(v))
        if c is None:
            continue
        text = c.name if type(c) is Atom else str(c)
        if c in represents:
            base = f"Obj_{represents[c]}"
        else:
            base = "".join(ch if ch.isalnum() else "_" for ch in text).capitalize()
            if any(ch.isdigit() for ch in text):
                base = base.upper()
        name = base
        k = 1
        while name in used:
            k += 1
            name = f"{base}_{k}"
        used.add(name)
        names[id(v)] = name
    in_ops = {id(v) for item in episode.skeleton
              for op in (item.ops if isinstance(item, Cluster) else [item.op]) for v in variables_of(op)}
    n = 10
    for item in episode.skeleton:
        ops = item.ops if isinstance(item, Cluster) else [item.op]
        for t in ops + item.features:
            for v in variables_of(t):
                if id(v) in names:
                    continue
                c = const_of.get(id(v))
                if id(v) not in in_ops and type(c) is Atom:
                    # a value an info fact ties to the key (a part type): its initials
                    name = "".join(w[:1] for w in c.name.split("_")).upper() or "V"
                    while name in used:
                        name += "_"
                    used.add(name)
                    names[id(v)] = name
                else:
                    names[id(v)] = f"_{n}"
                    n += 10
    return names


def show_episode(episode: Episode, names: dict[int, str] | None = None) -> str:
    """The Fig. 7 layout."""
    names = names if names is not None else episode.names
    w = Writer(True, var_names=names)
    lines = ["?- failure_recovery_episode(",
             f"    {w.text(episode.fop)},",
             f"    {w.text(episode.fdg)},",
             "    Plan_skeleton",
             ").",
             "Plan_skeleton = ["]
    for i, item in enumerate(episode.skeleton):
        feats = item.features
        ftext = "[ ]" if not feats else "[ " + ",\n      ".join(w.text(f) for f in feats) + " ]"
        if isinstance(item, Cluster):
            ops = ", ".join(w.text(o) for o in item.ops)
            lines.append(f"  [ [ {ops} ],")
            lines.append(f"    {ftext} ]")
        else:
            lines.append(f"  [ {w.text(item.op)}, {ftext} ]")
    lines.append("]")
    return "\n".join(lines)


def skeleton_json(episode: Episode, names: dict[int, str] | None = None) -> list[dict[str, Any]]:
    w = Writer(True, var_names=names if names is not None else episode.names)
    out = []
    for item in episode.skeleton:
        ops = item.ops if isinstance(item, Cluster) else [item.op]
        out.append({"ops": [w.text(o) for o in ops], "features": [w.text(f) for f in item.features],
                    "cluster": isinstance(item, Cluster)})
    return out


def episode_from_stored(fop: Any, fdg: Any, skeleton: Any, details: Any) -> Episode:
    d = deref(details)
    info = to_list(d.args[0]) if type(d) is Struct and d.name == "details" else []
    return Episode(fop, fdg, skeleton_from_term(skeleton), None, info or [])
