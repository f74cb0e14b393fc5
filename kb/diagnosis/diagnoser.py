"""Failure diagnosis from the cell's readings: a learned, readable decision tree
plus localization from the kb's contact geometry.

What the diagnoser sees is what the monitor saw (`kb.diagnosis.monitoring.FailureEvent`):
the failing elementary op's reading -- presence sensors, the 15 x 6
force/torque trace, sim time -- the readings of its task op so far, and the
believed state before the task op. Never the injected fault.

Classification. Features of the event (`features`): the elementary and task
op classes, which expectations broke (one flag per sensor kind of
monitoring.kb), presence before and after, per F/T channel the peak, mean,
final value, slope and time of peak, the planar force peak, the contact point
estimated from the moments, the press travel as a fraction of the mate's
depth. scikit-learn's DecisionTreeClassifier is induced from a labelled
fault-injection campaign (kb/diagnosis/campaign.py); the tree is exported as
kb data (`diagnosis_model.kb`: `diagnosis_node/2` facts, one
`diagnosis_rule/3` per leaf for `listing/1`, a frame per node for
`show_frame/1`) and is read back from that file for prediction: the kb is the
model of record.

Localization. A vertical reaction F at a point c of the held part's frame
gives, at the wrist sensor, the moments Tx = cy F and Ty = -cx F (the tool
frame is the part's frame: parts are gripped centred and aligned). The
contact point is the least-squares slope of (-Ty, Tx) against Fz over the
trace (the constant weight and insertion friction drop out). The candidate
loci are the components the part bears on that the believed state has in
place (`seat_candidate/4`: `mate_seat/3` and the contact points of
`seat_contact/5`); the nearest one is the defective one, e.g. sp1 (the inner
side of the cross bar) rather than peg1 or peg2 (its ends) in Fig. 4. The
distance ratio of the two nearest candidates gives the confidence.

State. The diagnosis term comes from `diagnosis_instance/4` (the class, the
failed op, the locus, the believed state); `failure_diagnosis/4` gives its
delete and add lists, applied to the believed state before the failed op; the
result is checked against the presence sensors and every disagreement is
reported. A class whose confidence is below `MIN_CONFIDENCE`, or one that does
not fit the failed operation, gives `unknown_failure(Op, Elementary)`: a
person must look.

Use::

    dx = Diagnoser(engine)                        # the shipped model
    d = dx.diagnose(event, task_op, believed_state_before)
    d.term, d.confidence, d.locus, d.failure_state, d.disagreements, d.unknown
"""
from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from recall.kb import KB_DIR
from recall.kb.diagnosis.monitoring import CHANNELS, Deviation, FailureEvent, Monitor, check_trace, knowledge_engine
from recall.kb.state import State
from recall.lang import Engine, RecallError, writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve, to_list, to_python

MODEL_FILE = KB_DIR / "diagnosis_model.kb"
MIN_CONFIDENCE = 0.6
MIN_FORCE_SPAN = 2.0     # N: below this the moments locate no contact
PERSON_MUST_LOOK = "no diagnosis fits the readings with enough confidence: a person must look"


class DiagnosisError(RecallError):
    """A model file or an input the diagnoser cannot use."""


# ---------------------------------------------------------------------------
# The vocabulary of features, from the kb.

@dataclass(frozen=True)
class Vocabulary:
    elementary: tuple[str, ...]
    tasks: tuple[str, ...]
    sensors: tuple[str, ...]

    @classmethod
    def of(cls, engine: Engine) -> Vocabulary:
        from recall.kb.cell_data import expansion_table
        table = expansion_table(engine)
        tasks, elems = set(), set()
        for tmpl, ops in table.rows:
            tasks.add(deref(tmpl).name)
            for o in to_list(ops) or []:
                elems.add(deref(o).name)
        sensors = {"controller", "ft"}
        s, p = Var(), Var()
        for _ in engine.run(Struct("sensor_path", (s, p))):
            sensors.add(deref(s).name)
        return cls(tuple(sorted(elems)), tuple(sorted(tasks)), tuple(sorted(sensors)))

    def names(self) -> list[str]:
        out = [f"elem_{e}" for e in self.elementary] + [f"task_{t}" for t in self.tasks]
        out += [f"broke_{s}" for s in self.sensors]
        out += ["holding_before", "holding_after", "in_position", "tool_on", "duration", "travel",
                "press_fraction"]
        for c in CHANNELS:
            out += [f"{c}_peak", f"{c}_mean", f"{c}_final", f"{c}_slope", f"{c}_tpeak"]
        out += ["fxy_peak", "fz_span", "contact_x", "contact_y", "contact_r"]
        return out


def contact_point(trace: Sequence[Sequence[float]]) -> tuple[float, float, float]:
    """(cx, cy, Fz span) of the vertical reaction, in the tool frame (see the
    module docstring); (0, 0, span) when the force hardly varies."""
    a = np.asarray(trace, dtype=float)
    fz = a[:, 2]
    span = float(fz.max() - fz.min())
    if span < MIN_FORCE_SPAN:
        return 0.0, 0.0, span
    d = fz - fz.mean()
    den = float(d @ d)
    cy = float(d @ (a[:, 3] - a[:, 3].mean())) / den
    cx = -float(d @ (a[:, 4] - a[:, 4].mean())) / den
    return cx, cy, span


def _flag(v: Any) -> float:
    return 1.0 if v is True else 0.0


class Features:
    """Feature vectors of failure events (the columns of `Vocabulary.names`)."""

    def __init__(self, engine: Engine, vocab: Vocabulary | None = None) -> None:
        self.engine = engine
        self.vocab = vocab or Vocabulary.of(engine)
        self.names = self.vocab.names()
        self._depth: dict[Any, float] = {}

    def depth(self, task_op: Any) -> float:
        if task_op not in self._depth:
            d = Var()
            self._depth[task_op] = 0.0
            for _ in self.engine.run(Struct("press_depth", (task_op, d))):
                self._depth[task_op] = float(deref(d))
                break
        return self._depth[task_op]

    def vector(self, event: FailureEvent) -> np.ndarray:
        v = self.vocab
        r = event.reading
        trace = np.asarray(check_trace(r.ft), dtype=float)
        elem = event.elementary[0]
        task = deref(event.task_op)
        task_name = task.name if type(task) in (Atom, Struct) else str(task)
        out: list[float] = [1.0 if elem == e else 0.0 for e in v.elementary]
        out += [1.0 if task_name == t else 0.0 for t in v.tasks]
        broke = {d.sensor.split("(", 1)[0] for d in event.deviations}
        out += [1.0 if s in broke else 0.0 for s in v.sensors]
        p, b = r.presence, event.before
        z_before = b.get("quill_z", p.get("quill_z", 0.0)) or 0.0
        travel = float(z_before) - float(p.get("quill_z", z_before) or 0.0)
        depth = self.depth(task) if elem == "press" else 0.0
        out += [_flag(b.get("gripper_holding")), _flag(p.get("gripper_holding")), _flag(p.get("in_position")),
                1.0 if p.get("tool") else 0.0, float(r.duration), travel,
                travel / depth if depth > 0 else 0.0]
        t = np.arange(len(trace), dtype=float)
        tc = t - t.mean()
        for c in range(6):
            x = trace[:, c]
            out += [float(np.abs(x).max()), float(x.mean()), float(x[-1]),
                    float(tc @ (x - x.mean()) / (tc @ tc)), float(np.abs(x).argmax()) / (len(x) - 1)]
        cx, cy, span = contact_point(trace)
        out += [float(np.hypot(trace[:, 0], trace[:, 1]).max()), span, cx, cy, math.hypot(cx, cy)]
        return np.asarray(out, dtype=float)


# ---------------------------------------------------------------------------
# The model: a tree as kb data.

@dataclass
class Node:
    feature: int = -1            # -1: a leaf
    threshold: float = 0.0
    left: int = -1               # feature <= threshold
    right: int = -1
    cls: str = ""
    confidence: float = 0.0
    support: int = 0


@dataclass
class TreeModel:
    features: list[str]
    nodes: list[Node]
    info: dict[str, Any] = field(default_factory=dict)

    def predict(self, x: Sequence[float]) -> Node:
        n = self.nodes[0]
        while n.feature >= 0:
            n = self.nodes[n.left if x[n.feature] <= n.threshold else n.right]
        return n

    @property
    def classes(self) -> list[str]:
        return sorted({n.cls for n in self.nodes if n.feature < 0})

    # -- from scikit-learn ----------------------------------------------------
    @classmethod
    def from_sklearn(cls, clf: Any, names: list[str], info: dict[str, Any]) -> TreeModel:
        t = clf.tree_
        nodes = []
        for i in range(t.node_count):
            if t.children_left[i] < 0:
                counts = np.asarray(t.value[i][0], dtype=float) * t.weighted_n_node_samples[i]
                j = int(counts.argmax())
                n = int(round(float(counts.sum())))
                conf = (float(counts[j]) + 1.0) / (n + 2)          # Laplace (class or not): small leaves are doubted
                nodes.append(Node(cls=str(clf.classes_[j]), confidence=round(conf, 4), support=n))
            else:
                nodes.append(Node(int(t.feature[i]), float(t.threshold[i]),
                                  int(t.children_left[i]), int(t.children_right[i])))
        return cls(list(names), nodes, info)

    # -- to and from kb text ----------------------------------------------------
    def to_kb(self) -> str:
        out = ["% diagnosis_model.kb -- the learned failure diagnosis model (generated: do not edit).",
               "%",
               f"% Made by: {self.info.get('command', 'recall diagnose train')}",
               "% A decision tree induced by scikit-learn's DecisionTreeClassifier from a",
               "% labelled fault-injection campaign on the simulated cell (kb/diagnosis/diagnoser.py).",
               "%   diagnosis_feature(I, Name)           column I of the feature vector",
               "%   diagnosis_node(Id, split(Feature, Threshold, IfLE, IfGT))",
               "%   diagnosis_node(Id, leaf(Class, Confidence, Support))",
               "%   diagnosis_rule(Class, Conditions, Confidence)   one per leaf",
               "% and a frame per node: ?- show_frame(diagnosis_tree). show_frame(dnode_0).",
               ""]
        for k in sorted(self.info):
            out.append(f"diagnosis_model_info({k}, {writeq(_term(self.info[k]))}).")
        out.append("")
        for i, name in enumerate(self.features):
            out.append(f"diagnosis_feature({i}, {name}).")
        out.append("")
        for i, n in enumerate(self.nodes):
            if n.feature < 0:
                out.append(f"diagnosis_node({i}, leaf({n.cls}, {n.confidence!r}, {n.support})).")
            else:
                out.append(f"diagnosis_node({i}, split({self.features[n.feature]}, {n.threshold!r}, "
                           f"{n.left}, {n.right})).")
        out.append("")
        for cls_, conds, conf in self.rules():
            out.append(f"diagnosis_rule({cls_}, [{', '.join(conds)}], {conf!r}).")
        out.append("")
        out += ["Frame: diagnosis_tree {", "isa: diagnosis_knowledge",
                "description: 'the learned failure diagnosis model: a decision tree over readings'",
                "root: dnode_0", f"classes: [{', '.join(self.classes)}]", "}", ""]
        for i, n in enumerate(self.nodes):
            if n.feature < 0:
                out += [f"Frame: dnode_{i} {{", "isa: diagnosis_leaf", f"diagnosis: {n.cls}",
                        f"confidence: {n.confidence!r}", f"support: {n.support}", "}", ""]
            else:
                out += [f"Frame: dnode_{i} {{", "isa: diagnosis_node",
                        f"test: {self.features[n.feature]} =< {n.threshold!r}",
                        f"if_true: dnode_{n.left}", f"if_false: dnode_{n.right}", "}", ""]
        return "\n".join(out)

    def rules(self) -> list[tuple[str, list[str], float]]:
        """One (class, conditions, confidence) per leaf, conditions root first."""
        out: list[tuple[str, list[str], float]] = []
        stack: list[tuple[int, list[str]]] = [(0, [])]
        while stack:
            i, conds = stack.pop()
            n = self.nodes[i]
            if n.feature < 0:
                out.append((n.cls, conds, n.confidence))
                continue
            f = self.features[n.feature]
            stack.append((n.right, conds + [f"{f} > {n.threshold!r}"]))
            stack.append((n.left, conds + [f"{f} =< {n.threshold!r}"]))
        return out

    @classmethod
    def from_engine(cls, engine: Engine, source: str = "the kb") -> TreeModel:
        """The model whose facts `engine` holds; DiagnosisError names what is wrong."""
        if ("diagnosis_node", 2) not in engine.preds or ("diagnosis_feature", 2) not in engine.preds:
            raise DiagnosisError(f"{source}: no diagnosis model (diagnosis_feature/2, diagnosis_node/2)")
        feats: dict[int, str] = {}
        i, n = Var(), Var()
        for _ in engine.run(Struct("diagnosis_feature", (i, n))):
            k = deref(i)
            if type(k) is not int:
                raise DiagnosisError(f"{source}: diagnosis_feature({writeq(k)}, ...): the index is not an integer")
            feats[k] = writeq(deref(n))
        if sorted(feats) != list(range(len(feats))):
            raise DiagnosisError(f"{source}: diagnosis_feature/2 indexes are not 0..{len(feats) - 1}")
        names = [feats[k] for k in range(len(feats))]
        index = {nm: k for k, nm in enumerate(names)}
        raw: dict[int, Any] = {}
        for _ in engine.run(Struct("diagnosis_node", (i, n))):
            k = deref(i)
            if type(k) is not int:
                raise DiagnosisError(f"{source}: diagnosis_node({writeq(k)}, ...): the id is not an integer")
            raw[k] = resolve(n)
        if 0 not in raw:
            raise DiagnosisError(f"{source}: the diagnosis tree has no root node 0")
        if sorted(raw) != list(range(len(raw))):
            raise DiagnosisError(f"{source}: diagnosis_node/2 ids are not 0..{len(raw) - 1}")
        nodes: list[Node] = [Node() for _ in range(max(raw) + 1)]
        for k, t in raw.items():
            if type(t) is Struct and t.name == "leaf" and len(t.args) == 3:
                c, conf, sup = (deref(a) for a in t.args)
                if type(c) is not Atom or not isinstance(conf, (int, float)) or not isinstance(sup, int):
                    raise DiagnosisError(f"{source}: diagnosis_node({k}, {writeq(t)}): expected leaf(Class, Conf, N)")
                nodes[k] = Node(cls=c.name, confidence=float(conf), support=sup)
            elif type(t) is Struct and t.name == "split" and len(t.args) == 4:
                f, th, lo, hi = (deref(a) for a in t.args)
                if type(f) is not Atom or f.name not in index:
                    raise DiagnosisError(f"{source}: diagnosis_node({k}, ...): unknown feature {writeq(f)}")
                # a child comes after its parent (as sklearn numbers them): no cycle, the walk ends
                if not isinstance(th, (int, float)) or lo not in raw or hi not in raw or not (k < lo and k < hi):
                    raise DiagnosisError(f"{source}: diagnosis_node({k}, {writeq(t)}): bad threshold or child")
                nodes[k] = Node(index[f.name], float(th), lo, hi)
            else:
                raise DiagnosisError(f"{source}: diagnosis_node({k}, {writeq(t)}): expected split/4 or leaf/3")
        info = {}
        if ("diagnosis_model_info", 2) in engine.preds:
            for _ in engine.run(Struct("diagnosis_model_info", (i, n))):
                info[writeq(deref(i))] = to_python(resolve(n))
        return cls(names, nodes, info)


def _term(v: Any) -> Any:
    from recall.lang.terms import from_python
    return from_python(v)


def load_model(path: str | Path = MODEL_FILE, engine: Engine | None = None) -> TreeModel:
    """Read a model file (in its own engine unless one is given): as data,
    never run -- only its facts (kb.sources.MODEL_FACTS) and the frames of
    its nodes; a directive or a rule is a DiagnosisError with its file:line."""
    from recall.kb.load import MODEL_FACTS, MODEL_FRAME_SLOTS, load_data_file
    e = engine or Engine()
    load_data_file(e, str(path), MODEL_FACTS, "diagnosis model file", frame_slots=MODEL_FRAME_SLOTS,
                   error=DiagnosisError)
    return TreeModel.from_engine(e, str(path))


# ---------------------------------------------------------------------------
# The diagnoser.

@dataclass
class Diagnosis:
    term: Any                       # ground diagnosis, or unknown_failure(Op, Elementary)
    confidence: float
    cls: str
    locus: str | None               # the component, object, tool or feeder it names
    obj: str | None                 # the object it names (the one representing the component)
    failure_state: State
    delete: list[Any]
    add: list[Any]
    disagreements: list[Deviation]
    seconds: float
    message: str = ""

    @property
    def unknown(self) -> bool:
        return type(self.term) is Struct and self.term.name == "unknown_failure"

    @property
    def text(self) -> str:
        return writeq(self.term)

    def to_json(self) -> dict[str, Any]:
        return {"diagnosis": self.text, "class": self.cls, "confidence": round(self.confidence, 3),
                "locus": self.locus, "object": self.obj, "unknown": self.unknown,
                "delete": [writeq(f) for f in self.delete], "add": [writeq(f) for f in self.add],
                "disagreements": [d.to_json() for d in self.disagreements], "message": self.message}


class Diagnoser:
    """Names the failure of a FailureEvent (see the module docstring)."""

    def __init__(self, engine: Engine | None = None, model: TreeModel | str | Path | None = None,
                 monitor: Monitor | None = None) -> None:
        self.engine = knowledge_engine(engine if engine is not None else (monitor.engine if monitor else None))
        self.monitor = monitor or Monitor(self.engine)
        self.features = Features(self.engine)
        if model is None or isinstance(model, (str, Path)):
            model = load_model(model or MODEL_FILE)
        self.model = model
        self.check_model()

    def check_model(self) -> None:
        if self.model.features != self.features.names:
            missing = [f for f in self.model.features if f not in self.features.names]
            raise DiagnosisError("the diagnosis model was made for other features"
                                 + (f" (unknown: {', '.join(missing[:5])})" if missing else "")
                                 + "; regenerate it with `recall diagnose train`")
        known = self.known_classes()
        bad = [c for c in self.model.classes if c not in known]
        if bad:
            raise DiagnosisError(f"the diagnosis model names unknown diagnoses: {', '.join(bad)} "
                                 f"(diagnosis_instance/4 knows {', '.join(sorted(known))})")

    def known_classes(self) -> set[str]:
        """The diagnosis templates of failure_diagnosis/4 (diagnoses.kb)."""
        d = Var()
        out = set()
        for _ in self.engine.run(Struct("failure_diagnosis", (d, Var(), Var(), Var()))):
            v = deref(d)
            if type(v) in (Atom, Struct):
                out.add(v.name)
        return out

    # -- the steps ------------------------------------------------------------
    def classify(self, event: FailureEvent) -> tuple[str, float, np.ndarray]:
        x = self.features.vector(event)
        leaf = self.model.predict(x)
        return leaf.cls, leaf.confidence, x

    def localize(self, task_op: Any, state: State, x: np.ndarray) -> tuple[str | None, float]:
        """The seat candidate nearest the contact point, and a confidence."""
        names = self.features.names
        cx, cy = x[names.index("contact_x")], x[names.index("contact_y")]
        cands = []
        b, dx, dy = Var(), Var(), Var()
        with self.engine.overlay(state) as e:
            for _ in e.run(Struct("seat_candidate", (task_op, b, dx, dy))):
                cands.append((math.hypot(cx - float(deref(dx)), cy - float(deref(dy))), writeq(deref(b))))
        if not cands:
            return None, 0.0
        cands.sort()
        if len(cands) == 1:
            return cands[0][1], 1.0
        d0, d1 = cands[0][0], cands[1][0]
        return cands[0][1], d1 / (d0 + d1) if d0 + d1 > 0 else 0.5

    def fresh_object(self, state: State) -> str:
        used = {a.name for f in state.facts if type(f) is Struct for a in f.args if type(a) is Atom}
        k = 1
        while f"unknown_{k}" in used:
            k += 1
        return f"unknown_{k}"

    def instance(self, cls: str, task_op: Any, locus: str | None, state: State) -> Any:
        d = Var()
        loc: Any = Atom(locus) if locus else Var()
        with self.engine.overlay(state) as e:
            for _ in e.run(Struct("diagnosis_instance", (Atom(cls), task_op, loc, d))):
                t = resolve(d)
                return t if not _has_vars(t) else None
        return None

    def updates(self, diagnosis: Any, task_op: Any) -> tuple[list[Any], list[Any]] | None:
        dl, al = Var(), Var()
        for _ in self.engine.run(Struct("failure_diagnosis", (diagnosis, task_op, dl, al))):
            dels, adds = to_list(resolve(dl)), to_list(resolve(al))
            if dels is None or adds is None or _has_vars(dels) or _has_vars(adds):
                return None
            return dels, adds
        return None

    def diagnose(self, event: FailureEvent, task_op: Any = None, state: State | None = None) -> Diagnosis:
        """The diagnosis of `event`; `state` is the believed state before the task op."""
        t0 = time.perf_counter()
        task_op = deref(task_op if task_op is not None else event.task_op)
        if isinstance(task_op, str):
            from recall.kb.cell_data import parse_op
            task_op = parse_op(task_op)
        state = state if state is not None else State(())
        cls, conf, x = self.classify(event)
        locus = None
        need = self.needs_locus(cls)
        if need == "seat":
            locus, lconf = self.localize(task_op, state, x)
            conf *= lconf
        elif need == "fresh":
            locus = self.fresh_object(state)
        term = self.instance(cls, task_op, locus, state) if conf >= MIN_CONFIDENCE and (locus or not need) else None
        upd = self.updates(term, task_op) if term is not None else None
        if term is None or upd is None:
            unknown = Struct("unknown_failure", (task_op, Atom(event.elementary[0])))
            return Diagnosis(unknown, conf, cls, None, None, state, [], [], [],
                             time.perf_counter() - t0, PERSON_MUST_LOOK)
        dels, adds = upd
        failure = state.apply([f for f in dels if f in state.facts], adds)
        disagreements = self.monitor.check_belief(failure, event.reading.presence)
        obj = self.diagnosis_object(term)
        return Diagnosis(term, conf, cls, self.locus_of(term), obj, failure, dels, adds, disagreements,
                         time.perf_counter() - t0)

    def needs_locus(self, cls: str) -> str | None:
        k = Var()
        for _ in self.engine.run(Struct("needs_locus", (Atom(cls), k))):
            return writeq(deref(k))
        return None

    def locus_of(self, diagnosis: Any) -> str | None:
        v = Var()
        for _ in self.engine.run(Struct("diagnosis_locus", (diagnosis, v))):
            return writeq(deref(v))
        return None

    @staticmethod
    def diagnosis_object(diagnosis: Any) -> str | None:
        """The first argument of the diagnosis, when it names an object."""
        args = getattr(diagnosis, "args", ())
        return writeq(args[0]) if args and type(deref(args[0])) is Atom else None


def _has_vars(t: Any) -> bool:
    from recall.lang.terms import variables_of
    return bool(variables_of(t))


# ---------------------------------------------------------------------------
# Induction and scoring.

def training_matrix(features: Features, examples: Sequence[Any]) -> tuple[np.ndarray, list[str]]:
    """(X, y) of the labelled examples (ones without a label are left out)."""
    rows, labels = [], []
    for ex in examples:
        if ex.event is not None and ex.label:
            rows.append(features.vector(ex.event))
            labels.append(ex.label)
    return np.asarray(rows, dtype=float), labels


def induce(features: Features, examples: Sequence[Any], seed: int, info: dict[str, Any]) -> TreeModel:
    """A decision tree over the examples' features, as a TreeModel."""
    from sklearn.tree import DecisionTreeClassifier
    X, y = training_matrix(features, examples)
    if len(set(y)) < 2:
        raise DiagnosisError("the training campaign gave fewer than two diagnosis classes")
    clf = DecisionTreeClassifier(min_samples_leaf=2, random_state=seed)
    clf.fit(X, y)
    return TreeModel.from_sklearn(clf, features.names, {**info, "classes": len(set(y)), "examples": len(y)})


@dataclass
class Score:
    """How a diagnoser did on a campaign, against the injected truth."""

    n: int = 0
    correct: int = 0
    localized: int = 0
    with_locus: int = 0
    unknown: int = 0
    seconds: list[float] = field(default_factory=list)
    confusion: dict[tuple[str, str], int] = field(default_factory=dict)

    def add(self, truth: str, predicted: str, locus_truth: str | None, locus: str | None, dt: float) -> None:
        self.n += 1
        self.correct += truth == predicted
        self.unknown += predicted == "unknown_failure"
        if locus_truth not in (None, "none"):
            self.with_locus += 1
            self.localized += truth == predicted and locus == locus_truth
        self.seconds.append(dt)
        self.confusion[(truth, predicted)] = self.confusion.get((truth, predicted), 0) + 1

    @property
    def accuracy(self) -> float:
        return self.correct / self.n if self.n else 0.0

    @property
    def localization(self) -> float:
        return self.localized / self.with_locus if self.with_locus else 0.0

    def to_json(self) -> dict[str, Any]:
        classes = sorted({c for k in self.confusion for c in k})
        return {"examples": self.n, "accuracy": round(self.accuracy, 4),
                "localization": round(self.localization, 4), "unknown": self.unknown,
                "ms_per_diagnosis": round(1000 * float(np.mean(self.seconds)) if self.seconds else 0.0, 3),
                "ms_max": round(1000 * max(self.seconds, default=0.0), 3),
                "classes": classes,
                "confusion": [[self.confusion.get((t, p), 0) for p in classes] for t in classes]}


def evaluate(diagnoser: Diagnoser, examples: Sequence[Any]) -> Score:
    score = Score()
    for ex in examples:
        if ex.event is None or not ex.label:
            continue
        d = diagnoser.diagnose(ex.event, ex.event.task_op, ex.state)
        score.add(ex.label, "unknown_failure" if d.unknown else d.cls, ex.locus, d.locus, d.seconds)
    return score
