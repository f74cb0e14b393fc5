"""Fault-injection campaigns on a cell: the labelled examples the diagnosis
model is induced from, the nominal runs its force/torque envelope is learned
from, and the held-out campaigns that score it.

The cell is passed in as a factory (`make_cell(fault_specs, seed)` returning
anything with the `sim.protocol.CellProtocol` methods): kb does not import
sim. A fault spec is text in the simulator's syntax (`recall sim --help`).

A campaign draws plans (the optimal nominal plan with random excursions from
kb/diagnosis_campaign.kb inserted, each step checked against the operators),
seeds and fault placements (every fault kind at many operations, components,
seats and positions). Placements are split between training and held-out by a
stable hash of their spec, and seeds are drawn from disjoint ranges, so a
held-out campaign shares neither with training. The injected fault only
labels the example (fault_class/3 of kb/fault_diagnosis.kb) and names the
locus the diagnosis should find; the diagnoser sees the readings.
"""
from __future__ import annotations

import random
import zlib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from recall.kb import KB_DIR
from recall.kb.cell_data import expand, layout_facts, parse_op
from recall.kb.diagnosis.dispatch import Dispatcher
from recall.kb.diagnosis.monitoring import ANY, CHANNELS, Envelope, FailureEvent, Monitor, knowledge_engine
from recall.kb.planning.estimates import fluent_for
from recall.kb.planning.planner import Step
from recall.kb.state import State
from recall.lang import Engine, writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve, to_list

CellFactory = Callable[[list[str], int], Any]
Progress = Callable[[dict], None]

HELDOUT_SEED_BASE = 1_000_000
ENVELOPE_REL_MARGIN = 0.25            # of the nominal band's width
ENVELOPE_ABS_MARGIN = (0.4, 0.4, 0.4, 0.016, 0.016, 0.016)   # 8 sigma of the sensor noise
KINDS = ("defective_seat", "defective_self", "slip", "collision", "obstacle_low", "obstacle_tall",
         "toolbreak", "jam", "empty")


@dataclass
class Plan:
    ops: list[Any]          # ground task-op terms
    states: list[State]     # states[i]: believed before ops[i]; states[-1]: after the last
    steps: list[Step]       # steps[i]: ops[i] checked against states[i]


@dataclass
class Example:
    faults: list[str]
    seed: int
    event: FailureEvent | None
    index: int                       # failed task op (0-based), or len(plan)
    state: State | None              # believed state before the failed op
    label: str | None                # diagnosis class the fault stands for
    locus: str | None                # what the diagnosis should name


def campaign_engine(engine: Engine | None = None) -> Engine:
    e = knowledge_engine(engine)
    if ("excursion", 2) not in e.preds:
        e.consult_file(str(KB_DIR / "diagnosis_campaign.kb"))
    return e


class Campaign:
    """Plans, placements and runs over one knowledge engine."""

    def __init__(self, make_cell: CellFactory, engine: Engine | None = None, problem: str | None = None) -> None:
        from recall.kb.planning.planner import default_problem, domain_for, plan_problem, problem_of
        self.engine = campaign_engine(engine)
        self.domain = domain_for(self.engine)
        self.make_cell = make_cell
        self.problem = problem = problem or default_problem(self.engine)
        result = plan_problem(problem, engine=self.engine)
        self.base_plan = [parse_op(str(op)) if isinstance(op, str) else op for op in result.plan]
        self.init, _ = problem_of(self.engine, self.domain, problem)
        self.layout = layout_facts(self.engine)
        self.scope = ProblemScope.of(self.engine, problem)
        self.other_plans = [ops for ops in situation_plans(problem) if self.states_of(ops) is not None]
        self.expansions: dict[Any, list[tuple]] = {}     # task op -> elementary ops, for every run

    def base(self, rng: random.Random) -> list[Any]:
        """The optimal plan half of the time, else a plan of a situation file
        (another order of the same assembly, with the operator's recovery)."""
        if self.other_plans and rng.random() < 0.5:
            return rng.choice(self.other_plans)
        return self.base_plan

    # -- plans --------------------------------------------------------------------
    def states_of(self, ops: Sequence[Any]) -> Plan | None:
        run = self.domain.replay(self.init, ops)
        return Plan(list(ops), run.states, run.steps) if run.ok else None

    def excursions(self, op: Any) -> list[list[Any]]:
        steps = Var()
        out = []
        for _ in self.engine.run(Struct("excursion", (op, steps))):
            out.append(to_list(resolve(steps)) or [])
        return out

    def plan(self, rng: random.Random, rate: float) -> Plan:
        """The nominal plan with excursions inserted after some of its ops."""
        ops: list[Any] = []
        state = self.init
        for op in self.base(rng):
            ops.append(op)
            check, step = self.domain.check_step(state, op)
            state = self.domain.apply(state, step)
            if rng.random() < rate:
                choices = self.excursions(op)
                if choices:
                    extra = rng.choice(choices)
                    trial = self.states_of_from(state, extra)
                    if trial is not None:
                        ops.extend(extra)
                        state = trial
        plan = self.states_of(ops)
        assert plan is not None
        return plan

    def states_of_from(self, state: State, ops: Sequence[Any]) -> State | None:
        run = self.domain.replay(state, ops)
        return run.state if run.ok else None

    # -- placements ------------------------------------------------------------
    def facts(self, name: str) -> list[tuple]:
        return [f[1:] for f in self.layout if f[0] == name]

    def placements(self, plan: Plan, kind: str, rng: random.Random) -> list[tuple[str, str | None]]:
        """(fault spec, locus) pairs of `kind` that concern this plan."""
        out: list[tuple[str, str | None]] = []
        seats = {}
        rep = fluent_for(self.engine, "rep")
        for prod, comp, base in self.facts("mate_seat"):
            if prod == self.scope.product:
                seats.setdefault(comp, []).append(base)
        for i, op in enumerate(plan.ops):
            name = op.name
            args = [raw(a) for a in op.args]
            st = plan.states[i]
            if name == "assemble" and kind == "defective_seat":
                comp = args[3]
                for base in seats.get(comp, []):
                    obj = represented(st, base, rep)
                    if obj is None:
                        continue
                    target = rng.choice([base, obj])
                    out.append((f"defective:{target}@{comp}", base))
            if name == "assemble" and kind == "defective_self":
                out.append((f"defective:{rng.choice([args[3], args[2]])}@self", writeq(op.args[2])))
            if kind == "slip" and name in ("assemble", "place_part_in_pallet", "putdown_object"):
                out.append((f"slip:op={i + 1},at={rng.uniform(0.15, 0.85):.2f}", writeq(op.args[2])))
            if kind == "collision" and any(e[0] == "move_above" for e in expand(self.engine, op)):
                out.append((f"collision:op={i + 1},at={rng.uniform(0.15, 0.85):.2f}", "none"))
        if kind in ("obstacle_low", "obstacle_tall"):
            h = "0.02" if kind == "obstacle_low" else "0.15"
            for x, y in self.device_points():
                dx, dy = rng.uniform(-0.004, 0.004), rng.uniform(-0.004, 0.004)
                out.append((f"obstacle:{x + dx:.4f},{y + dy:.4f},h={h}", "none"))
        sc = self.scope
        if kind == "toolbreak":
            out += [(f"toolbreak:{t}", t) for t, _ in self.facts("tool_home") if t in sc.tools]
        if kind in ("jam", "empty"):
            out += [(f"{kind}:{fd}", fd) for fd, *_ in self.facts("feeder_pose") if fd in sc.feeders]
        return out

    def device_points(self) -> list[tuple[float, float]]:
        """Where the arm descends for this problem: tool places, the slots of
        the feeders it uses, its product's mate poses in its fixture, the
        stock slots of its pallets when presented."""
        sc = self.scope
        pts = [(x, y) for _, x, y, _ in self.facts("tool_place_pose")]
        pts += [(x, y) for fd, x, y, _ in self.facts("feeder_pose") if fd in sc.feeders]
        for fix, fx, fy, _ in self.facts("fixture_pose"):
            if fix != sc.fixture:
                continue
            for prod, _comp, _part, dx, dy, *_ in self.facts("mate_pose"):
                if prod == sc.product:
                    pts.append((fx + dx, fy + dy))
        for _ps, px, py, _ in self.facts("pallet_slot_pose"):
            for pal, _slot, _part, dx, dy, _ in self.facts("pallet_stock_slot"):
                if pal in sc.pallets:
                    pts.append((px + dx, py + dy))
        return pts

    # -- runs ---------------------------------------------------------------------
    def run(self, plan: Plan, faults: list[str], seed: int, monitor: Monitor,
            record: Callable[[Any, tuple, str, Any], None] | None = None,
            belief: bool = True) -> tuple[FailureEvent | None, int]:
        """Run the plan on a fresh cell, monitored by the supervisor's
        dispatcher; the first failure event and the index of its operation."""
        dispatcher = Dispatcher(self.domain, monitor, self.make_cell(faults, seed), plan.states[0],
                                expansions=self.expansions, on_reading=record, check_belief=belief)
        for i, step in enumerate(plan.steps):
            done = dispatcher.run(step)
            if done.event is not None:
                return done.event, i
        return None, len(plan.ops)

    def label(self, spec: str) -> str | None:
        kind, _, rest = spec.partition(":")
        seat = rest.split("@", 1)[1] if kind == "defective" and "@" in rest else "none"
        c = Var()
        for _ in self.engine.run(Struct("fault_class", (Atom(kind), Atom(seat), c))):
            return writeq(deref(c))
        return None

    def examples(self, n: int, seed: int, split: str, monitor: Monitor, kinds: Iterable[str] = KINDS,
                 excursion_rate: float = 0.15, progress: Progress | None = None) -> list[Example]:
        """`n` runs, each with one fault drawn from the placements of `split`
        ('train' or 'heldout'), kinds in turn."""
        rng = random.Random(seed * 7919 + (1 if split == "heldout" else 0))
        kinds = list(kinds)
        seed_base = (HELDOUT_SEED_BASE if split == "heldout" else 0) + seed * 10_000
        out: list[Example] = []
        tries = 0
        while len(out) < n and tries < 4 * n:
            kind = kinds[tries % len(kinds)]
            tries += 1
            plan = self.plan(rng, excursion_rate)
            places = [p for p in self.placements(plan, kind, rng) if split_of(p[0], kind) in (split, "any")]
            if not places:
                continue
            spec, locus = rng.choice(places)
            run_seed = seed_base + tries
            ev, i = self.run(plan, [spec], run_seed, monitor)
            if ev is None:
                continue       # the fault never came into play
            out.append(Example([spec], run_seed, ev, i, plan.states[i], self.label(spec), locus))
            if progress:
                progress({"examples": len(out), "of": n, "fault": spec})
        return out

    # -- the envelope -------------------------------------------------------------
    def learn_envelope(self, runs: int, seed: int, excursion_rate: float = 0.3,
                       progress: Progress | None = None) -> dict[tuple[str, str, str], tuple[list, list]]:
        """Per-key min/max bands of nominal runs over `runs` seeds, with the margins."""
        monitor = Monitor(self.engine, Envelope({}))
        lo: dict[tuple[str, str, str], np.ndarray] = {}
        hi: dict[tuple[str, str, str], np.ndarray] = {}
        rng = random.Random(seed)

        def record(op: Any, elem: tuple, load: str, r: Any) -> None:
            a = np.asarray(r.ft, dtype=float)
            for key in ((op.name, elem[0], load), (op.name, elem[0], ANY), (ANY, elem[0], ANY)):
                if key in lo:
                    lo[key] = np.minimum(lo[key], a.min(axis=0))
                    hi[key] = np.maximum(hi[key], a.max(axis=0))
                else:
                    lo[key], hi[key] = a.min(axis=0), a.max(axis=0)

        for k in range(runs):
            plan = self.plan(rng, excursion_rate) if k else self.states_of(self.base_plan)
            if k <= len(self.other_plans) and k:
                plan = self.states_of(self.other_plans[k - 1])
            assert plan is not None
            ev, i = self.run(plan, [], seed * 10_000 + k, monitor, record)
            if ev is not None:
                raise RuntimeError(f"a nominal run deviates at {writeq(ev.task_op)}: {ev.expectation}")
            if progress:
                progress({"runs": k + 1, "of": runs})
        out = {}
        for key in lo:
            w = hi[key] - lo[key]
            m = ENVELOPE_REL_MARGIN * w + np.asarray(ENVELOPE_ABS_MARGIN)
            out[key] = ([float(v) for v in lo[key] - m], [float(v) for v in hi[key] + m])
        return out


@dataclass(frozen=True)
class ProblemScope:
    """The resources one problem uses, from the kb: its product and fixture,
    the grippers and feeders of its part types, the pallets of its stock.
    Faults are drawn among these (a jammed feeder the product never uses
    would never act)."""

    product: str
    fixture: str | None
    tools: frozenset[str]
    feeders: frozenset[str]
    pallets: frozenset[str]

    @classmethod
    def of(cls, engine: Engine, problem: str) -> ProblemScope:
        def names(goal: str) -> list[str]:
            return [raw(s["X"]) for s in engine.solve_text(goal)]
        p = writeq(Atom(problem))
        product = next(iter(names(f"problem({p}, X)")), problem)
        q = writeq(Atom(product))
        fixture = next(iter(names(f"product_fixture({q}, X)")), None)
        return cls(product, fixture,
                   frozenset(names(f"mate({q}, _, P, _, _, _), part_tool(P, X)")),
                   frozenset(names(f"mate({q}, _, P, _, _, _), part_feeder(P, X)")),
                   frozenset(names(f"pallet_stock({p}, X, _, _)")))


def situation_plans(problem: str) -> list[list[Any]]:
    """Plans of the shipped situation files for `problem`: the plan before the
    failure followed by the operator's recovery, or by the failed operation."""
    out = []
    from recall.kb.load import load_situation

    for path in sorted((KB_DIR / "situations").glob("*.kb")):
        e = Engine()
        load_situation(e, str(path))        # data, never run
        i, p, plan, f, demo = Var(), Var(), Var(), Var(), Var()
        for _ in e.run(Struct("plan_before_failure", (i, Atom(problem), plan))):
            before = to_list(resolve(plan)) or []
            sid = deref(i)
            rest: list[Any] = []
            if ("recovery_demonstration", 2) in e.preds:
                for _ in e.run(Struct("recovery_demonstration", (sid, demo))):
                    rest = to_list(resolve(demo)) or []
            if not rest:
                for _ in e.run(Struct("failure_situation", (sid, p, Var(), f))):
                    rest = [resolve(f)]
            out.append(before + rest)
    return out


def raw(t: Any) -> str:
    """The name of an atom as the fault syntax writes it (unquoted)."""
    t = deref(t)
    return t.name if type(t) is Atom else writeq(t)


def represented(state: State, comp: str, rep: str) -> str | None:
    """The object that represents `comp` in `state` (`rep`: the fluent that says so)."""
    for f in state.facts:
        if type(f) is Struct and f.name == rep and raw(f.args[0]) == comp:
            return raw(f.args[1])
    return None


def split_of(spec: str, kind: str) -> str:
    """'heldout' for about a quarter of the placements, by a stable hash; the
    few placements of tool and feeder faults are split by seed only."""
    if kind in ("toolbreak", "jam", "empty"):
        return "any"
    return "heldout" if zlib.crc32(spec.split(",at=")[0].encode()) % 4 == 0 else "train"


def envelope_kb(bands: dict[tuple[str, str, str], tuple[list, list]], command: str) -> str:
    """The envelope as kb text."""
    out = ["% diagnosis_envelope.kb -- the nominal force/torque envelope (generated: do not edit).",
           "%", f"% Made by: {command}",
           "% Learned from nominal runs of the optimal plan with random excursions, over",
           f"% many seeds; margin {ENVELOPE_REL_MARGIN:g} of the band plus {list(ENVELOPE_ABS_MARGIN)}.",
           "%   ft_envelope(TaskOp, ElementaryOp, Load, [Lo x 6], [Hi x 6])   channels "
           + " ".join(CHANNELS), ""]
    for key in sorted(bands):
        lo, hi = bands[key]
        t, e, ld = key
        out.append(f"ft_envelope({t}, {e}, {ld}, [{', '.join(f'{v:.4f}' for v in lo)}], "
                   f"[{', '.join(f'{v:.4f}' for v in hi)}]).")
    return "\n".join(out) + "\n"
