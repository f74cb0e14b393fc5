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
    detected: bool | None = None           # the fault acted and a failure was seen at its operation
    diagnosed: bool | None = None          # ... with the diagnosis class the fault stands for
    expected_class: str | None = None

    def to_json(self) -> dict[str, Any]:
        return {"product": self.index, "faults": self.faults, "seed": self.seed, "completed": self.completed,
                "interventions": self.interventions, "crashed": self.crashed, "detected": self.detected,
                "diagnosis_correct": self.diagnosed,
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

    def recovery_seconds_by(self) -> dict[str, float | None]:
        """The median recovery time of the failures each one recovered (an
        episode, the operator, the planner as expert, the search): what reuse
        saves, in the time a user waits; None where it recovered none."""
        times: dict[str, list[float]] = {by: [] for by in RECOVERED_BY if by != "none"}
        for f in self.failures():
            if f.recovered_by in times:
                times[f.recovered_by].append(f.recovery_seconds)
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
                "supervisor_overhead": round(1 - physics / wall, 4) if wall else 0.0,
                "wall_seconds": round(self.wall_seconds, 3),
                "runs": [p.to_json() for p in ps]}


class SupervisedCampaign:
    """Products in a row on one store, one drawn fault each."""

    def __init__(self, make_cell: CellFactory, truth: Truth, engine: Engine, store: Any, demonstrator: Any,
                 kinds: Iterable[str] = DEFAULT_KINDS, problem: str | None = None,
                 excursion_rate: float = EXCURSION_RATE, order: str = DEFAULT_ORDER, heuristic: str = "kb") -> None:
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
            kind = rng.choice(placement_kinds(rng.choice(self.kinds)))
            places = self.campaign.placements(plan, kind, rng)
            if places:
                return plan, rng.choice(places)[0]
        raise CampaignError(f"no placement of the fault kinds {', '.join(self.kinds)} in the plans")

    def run(self, n: int, seed: int, progress: Callable[[dict[str, Any]], None] | None = None) -> CampaignReport:
        rng = random.Random(seed)
        report = self.report = CampaignReport()     # the products so far, should the run be interrupted
        t0 = time.perf_counter()
        for k in range(1, n + 1):
            plan, spec = self.draw(rng)
            run_seed = seed * 100_003 + k
            report.products.append(self.product(k, plan, spec, run_seed))
            report.wall_seconds = time.perf_counter() - t0
            if progress is not None:
                progress({"product": k, "of": n, "fault": spec, "completed": report.products[-1].completed,
                          "interventions": report.products[-1].interventions})
        report.wall_seconds = time.perf_counter() - t0
        return report

    def product(self, k: int, plan: Plan, spec: str, seed: int) -> ProductRun:
        try:
            cell = self.make_cell([spec], seed, plan.ops)
            sup = Supervisor(cell, engine=self.engine, store=self.store, demonstrator=self.demonstrator,
                             problem=self.problem, order=self.order, heuristic=self.heuristic)
            result = sup.run(plan.ops)
        except Exception as exc:       # a crash is counted, the campaign goes on
            tb = traceback.format_exc(limit=3)
            return ProductRun(k, [spec], seed, False, None, 0, f"{type(exc).__name__}: {exc}\n{tb}")
        for f in result.failures:
            f.truth = self.truth(cell, f.task_index)
        acted = [i for i, s in getattr(cell, "fault_log", [])]
        expected = self.campaign.label(spec)
        run = ProductRun(k, [spec], seed, result.completed, result, result.interventions, expected_class=expected)
        if acted:
            first = acted[0]
            at = [f for f in result.failures if f.task_index == first]
            run.detected = bool(at)
            run.diagnosed = bool(at) and at[0].diagnosis_class == expected
        return run


def family_text(family: tuple[str, str]) -> str:
    return f"{family[0]} / {family[1]}"


def op_name(op: Any) -> str:
    return writeq(op).split("(", 1)[0]
