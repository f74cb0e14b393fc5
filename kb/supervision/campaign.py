"""Supervised campaigns: many products in a row on one episode store, each
with random faults, scored against the injected truth.

Each product gets a plan (the optimal one, another assembly order from the
shipped situations, with random excursions -- put down and pick up again,
take off and put back -- so that failures happen in many operations) and one
fault drawn from the placements of kb.diagnosis.campaign: kind, place, seat
and operation. The supervisor sees readings only; the cell's own log of the
faults that acted (`truth(cell, task_index)`, given by the caller) scores
detection and diagnosis, and the failures' (failed-op, diagnosis) families
say whether later failures of a family were recovered from its episode.
"""
from __future__ import annotations

import random
import statistics
import time
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from recall.kb.diagnosis.campaign import Campaign, Plan
from recall.kb.episodes.recovery import DEFAULT_ORDER
from recall.kb.supervision.supervisor import RECOVERED_BY, REPEATED, SupervisionResult, Supervisor
from recall.lang import Engine, writeq
from recall.lang.memory import out_of_memory

# the simulator's fault kinds and the placement kinds that draw them
FAULT_KINDS = {"defective": ("defective_seat", "defective_self"), "slip": ("slip",),
               "collision": ("collision",), "obstacle": ("obstacle_low", "obstacle_tall"),
               "toolbreak": ("toolbreak",), "jam": ("jam",), "empty": ("empty",)}
DEFAULT_KINDS = ("defective", "slip", "collision")
EXCURSION_RATE = 0.1

CellFactory = Callable[[list[str], int, list[Any]], Any]   # (fault specs, seed, the plan's ops)
Truth = Callable[[Any, int], list[str]]


class CampaignError(ValueError):
    pass


PLACEMENT_KINDS = {k for ks in FAULT_KINDS.values() for k in ks}


def parse_kinds(text: str | Iterable[str]) -> list[str]:
    """Fault kinds of the simulator (defective, slip, ...), or finer
    placement kinds (defective_seat, defective_self, obstacle_low, ...), or all."""
    kinds = [k.strip() for k in (text.split(",") if isinstance(text, str) else text) if k.strip()]
    if kinds == ["all"]:
        return list(FAULT_KINDS)
    bad = [k for k in kinds if k not in FAULT_KINDS and k not in PLACEMENT_KINDS]
    if bad or not kinds:
        raise CampaignError(f"unknown fault kind {', '.join(bad) or '(none given)'} "
                            f"(kinds: {', '.join(FAULT_KINDS)}, or all; or one of "
                            f"{', '.join(sorted(PLACEMENT_KINDS))})")
    return kinds


def placement_kinds(kind: str) -> tuple[str, ...]:
    return FAULT_KINDS.get(kind, (kind,))


@dataclass
class ProductRun:
    index: int
    faults: list[str]
    seed: int
    completed: bool
    result: SupervisionResult | None
    interventions: int
    crashed: str | None = None
    no_recovery: bool = False              # stopped because no recovery exists (`recall supervise`'s exit 5)
    detected: bool | None = None           # the fault acted and a failure was seen at its operation
    diagnosed: bool | None = None          # ... with the diagnosis class the fault stands for
    expected_class: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"product": self.index, "faults": self.faults, "seed": self.seed, "completed": self.completed,
                "no_recovery": self.no_recovery, "interventions": self.interventions, "crashed": self.crashed, "detected": self.detected,
                "diagnosis_correct": self.diagnosed,
                "stopped": self.result.stopped if self.result else None,
                "failures": [f.to_json() for f in self.result.failures] if self.result else []}


@dataclass
class CampaignReport:
    products: list[ProductRun] = field(default_factory=list)
    wall_seconds: float = 0.0

    def failures(self) -> list[Any]:
        return [f for p in self.products if p.result for f in p.result.failures]

    def recovered_by(self) -> dict[str, int]:
        out = {"episode": 0, "operator": 0, "planner": 0, "search": 0, "none": 0}
        for f in self.failures():
            out[f.recovered_by] = out.get(f.recovered_by, 0) + 1
        return out

    def recovery_seconds_by(self, what: str = "recovery_seconds") -> dict[str, float | None]:
        """The median recovery time of the failures each one recovered (an
        episode, the operator, the planner as expert, the search): what reuse
        saves, in the time a user waits; None where it recovered none. With
        `what="planning_seconds"`, the time to the recovery's steps alone
        (the cell's motions, the same for every provenance, left out)."""
        times: dict[str, list[float]] = {by: [] for by in RECOVERED_BY if by != "none"}
        for f in self.failures():
            if f.recovered_by in times:
                times[f.recovered_by].append(getattr(f, what))
        return {by: round(statistics.median(ts), 4) if ts else None for by, ts in times.items()}

    def families(self) -> dict[tuple[str, str], list[Any]]:
        """(failed-op name, diagnosis class) -> its failures, in order."""
        out: dict[tuple[str, str], list[Any]] = {}
        for f in self.failures():
            out.setdefault((f.op.split("(", 1)[0], f.diagnosis_class), []).append(f)
        return out

    def later_from_episodes(self) -> tuple[int, int]:
        """Of the failures that came after their family's first demonstration,
        (recovered from an episode, all)."""
        hit = total = 0
        for fs in self.families().values():
            seen = False
            for f in fs:
                if seen:
                    total += 1
                    hit += f.recovered_by == "episode"
                seen = seen or f.demonstrated
        return hit, total

    def later_repeats(self) -> tuple[int, int]:
        """Of those later failures, the ones that are a failure coming back
        right after its recovery (a cause that stayed, remedied by the kb's
        repeated_failure_remedy/2): (recovered from an episode, all)."""
        hit = total = 0
        for fs in self.families().values():
            seen = False
            for f in fs:
                if seen and f.depth > 0 and f.message.startswith(REPEATED):
                    total += 1
                    hit += f.recovered_by == "episode"
                seen = seen or f.demonstrated
        return hit, total

    def belief_after_recoveries(self) -> tuple[int, int]:
        checks = [f.belief_matches_sensors for f in self.failures() if f.belief_matches_sensors is not None]
        return sum(bool(c) for c in checks), len(checks)

    def to_json(self) -> dict[str, Any]:
        ps = self.products
        scored = [p for p in ps if p.detected is not None]
        physics = sum(p.result.physics_seconds for p in ps if p.result)
        wall = sum(p.result.wall_seconds for p in ps if p.result)
        ok_belief, n_belief = self.belief_after_recoveries()
        later, later_n = self.later_from_episodes()
        return {"products": len(ps), "completed": sum(p.completed for p in ps),
                "no_recovery": sum(p.no_recovery for p in ps),
                "faults_injected": sum(len(p.faults) for p in ps),
                "failures_during_recoveries": sum(f.depth > 0 for f in self.failures()),
                "failures": len(self.failures()),
                "faults_acted": len(scored),
                "detected": sum(bool(p.detected) for p in scored),
                "diagnosis_correct": sum(bool(p.diagnosed) for p in scored),
                "recovered_by": self.recovered_by(),
                "interventions_by_product": [p.interventions for p in ps],
                "families": len(self.families()),
                "later_failures_from_episodes": [later, later_n],
                "later_repeated_failures": list(self.later_repeats()),
                "belief_matches_after_recoveries": [ok_belief, n_belief],
                "crashes": sum(p.crashed is not None for p in ps),
                "recovery_seconds": [round(f.recovery_seconds, 4) for f in self.failures()],
                "recovery_seconds_by": self.recovery_seconds_by(),
                "planning_seconds_by": self.recovery_seconds_by("planning_seconds"),
                "supervisor_overhead": round(1 - physics / wall, 4) if wall else 0.0,
                "wall_seconds": round(self.wall_seconds, 3),
                "runs": [p.to_json() for p in ps]}


class SupervisedCampaign:
    """Products in a row on one store, one drawn fault each."""

    def __init__(self, make_cell: CellFactory, truth: Truth, engine: Engine, store: Any, demonstrator: Any,
                 kinds: Iterable[str] = DEFAULT_KINDS, problem: str | None = None,
                 excursion_rate: float = EXCURSION_RATE, order: str = DEFAULT_ORDER, heuristic: str = "kb",
                 faults_per_product: int = 1) -> None:
        if faults_per_product < 1:
            raise CampaignError(f"faults per product must be at least 1, not {faults_per_product}")
        self.faults_per_product = faults_per_product
        self.make_cell = make_cell
        self.truth = truth
        self.engine = engine
        self.store = store
        self.demonstrator = demonstrator
        self.kinds = parse_kinds(list(kinds))
        self.excursion_rate = excursion_rate
        self.order = order                # the guided search's node order, for every product
        self.heuristic = heuristic        # the recovery searches' estimate, for every product
        self.campaign = Campaign(lambda specs, seed: make_cell(specs, seed, []), engine, problem)
        self.problem = self.campaign.problem

    def draw(self, rng: random.Random) -> tuple[Plan, str]:
        """A plan and one fault that concerns it."""
        for _ in range(50):
            plan = self.campaign.plan(rng, self.excursion_rate)
            spec = self.draw_fault(plan, rng)
            if spec is not None:
                return plan, spec
        raise CampaignError(f"no placement of the fault kinds {', '.join(self.kinds)} in the plans")

    def draw_fault(self, plan: Plan, rng: random.Random, taken: Iterable[str] = ()) -> str | None:
        """One fault of a kind drawn from the campaign's that concerns `plan`
        and is none of `taken` (nor another one on the same tool, feeder or
        operation), or None."""
        taken = list(taken)
        busy = {_locus(s) for s in taken}
        kind = rng.choice(placement_kinds(rng.choice(self.kinds)))
        places = [p for p, _ in self.campaign.placements(plan, kind, rng) if p not in taken and _locus(p) not in busy]
        return rng.choice(places) if places else None

    def draw_many(self, rng: random.Random) -> tuple[Plan, list[str]]:
        """A plan and `faults_per_product` faults: the first drawn as for one;
        the second, when the first fires at a known operation, a collision
        timed for the recovery of the first (the cell numbers every task
        operation it runs, the recovery's too: the second operation after the
        failed one, the first that moves the arm in most recoveries -- the
        first is often a repair, the removal of an intruder or a feed, none
        of which moves it; a recovery shorter than that meets the collision
        in the next nominal operation, or not at all); the others drawn
        across the kinds like the first (several tries each; fewer faults
        when no other placement is left)."""
        plan, first = self.draw(rng)
        specs = [first]
        if self.faults_per_product >= 2:
            at = firing_op(plan, first)
            if at is not None:
                specs.append(f"collision:op={at + 2},at={rng.uniform(0.2, 0.8):.2f}")
        while len(specs) < self.faults_per_product:
            spec = next((s for s in (self.draw_fault(plan, rng, specs) for _ in range(10)) if s is not None), None)
            if spec is None:
                break
            specs.append(spec)
        return plan, specs

    def run(self, n: int, seed: int, progress: Callable[[dict[str, Any]], None] | None = None) -> CampaignReport:
        rng = random.Random(seed)
        report = self.report = CampaignReport()     # the products so far, should the run be interrupted
        t0 = time.perf_counter()
        for k in range(1, n + 1):
            if self.faults_per_product == 1:
                plan, spec = self.draw(rng)        # the draws of a one-fault campaign as they always were
                specs = [spec]
            else:
                plan, specs = self.draw_many(rng)
            run_seed = seed * 100_003 + k
            report.products.append(self.product(k, plan, specs, run_seed))
            report.wall_seconds = time.perf_counter() - t0
            if progress is not None:
                progress({"product": k, "of": n, "fault": " ".join(specs),
                          "completed": report.products[-1].completed,
                          "interventions": report.products[-1].interventions})
        report.wall_seconds = time.perf_counter() - t0
        return report

    def product(self, k: int, plan: Plan, specs: str | list[str], seed: int) -> ProductRun:
        specs = [specs] if isinstance(specs, str) else list(specs)
        try:
            cell = self.make_cell(specs, seed, plan.ops)
            sup = Supervisor(cell, engine=self.engine, store=self.store, demonstrator=self.demonstrator,
                             problem=self.problem, order=self.order, heuristic=self.heuristic)
            result = sup.run(plan.ops)
        except Exception as exc:       # a crash is counted, the campaign goes on
            if out_of_memory(exc):     # the budget reached (--memory): the campaign stops
                raise
            tb = traceback.format_exc(limit=3)
            return ProductRun(k, specs, seed, False, None, 0, f"{type(exc).__name__}: {exc}\n{tb}")
        for f in result.failures:
            f.truth = self.truth(cell, f.task_index)
        log = list(getattr(cell, "fault_log", []))
        acted = [i for i, s in log]
        # the first fault that acted is the one detection and diagnosis are scored on
        spec = log[0][1] if log and log[0][1] in specs else specs[0]
        expected = self.campaign.label(spec)
        run = ProductRun(k, specs, seed, result.completed, result, result.interventions, expected_class=expected,
                         no_recovery=result.no_recovery)
        if acted:
            first = acted[0]
            at = [f for f in result.failures if f.task_index == first]
            run.detected = bool(at)
            run.diagnosed = bool(at) and at[0].diagnosis_class == expected
        return run


def _locus(spec: str) -> str:
    """What a fault spec acts on: two faults on one locus are one too many."""
    kind, _, rest = spec.partition(":")
    if kind in ("slip", "collision"):
        return "op=" + rest.split(",", 1)[0].removeprefix("op=")
    if kind == "defective":
        return "seat:" + rest
    return f"{kind}:{rest}" if kind == "obstacle" else "device:" + rest


def firing_op(plan: Plan, spec: str) -> int | None:
    """The (1-based) operation of `plan` at which the fault of `spec` first
    acts when it is the only one, as far as the plan shows: its op=N, the
    assembly of its seat's component or of itself, the first operation using
    its tool or feeder; None for an obstacle."""
    kind, _, rest = spec.partition(":")
    if kind in ("slip", "collision"):
        return int(rest.split(",", 1)[0].removeprefix("op="))
    target, _, seat = rest.partition("@")
    for i, op in enumerate(plan.ops, 1):
        args = [writeq(a) for a in getattr(op, "args", ())]
        name = getattr(op, "name", "")
        if kind == "defective" and name == "assemble" and len(args) > 3:
            if (seat == "self" and target in (args[2], args[3])) or (seat not in ("", "self") and args[3] == seat):
                return i
        if kind in ("toolbreak", "jam", "empty") and target in args:
            return i
    return None


def family_text(family: tuple[str, str]) -> str:
    return f"{family[0]} / {family[1]}"


def op_name(op: Any) -> str:
    return writeq(op).split("(", 1)[0]
