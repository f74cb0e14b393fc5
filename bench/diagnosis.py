"""Benchmark: failure detection and diagnosis from the cell's sensors.

    python bench/diagnosis.py [--train N] [--heldout N] [--nominal N] [--seed S]

In one run, on the simulated cell:
  * false alarms: the monitor over --nominal nominal runs (plans with random
    excursions, other orders of the assembly; seeds never used in training);
  * a training campaign (--train failures) and a held-out campaign (--heldout
    failures; seeds and fault placements disjoint from training), every fault
    kind at many operations, components, seats and positions;
  * detection: every held-out fault that stops an operation, and how many of
    them the presence sensors and the envelope see (not only the controller);
  * the decision tree induced from the training campaign, the shipped model
    (kb/diagnosis_model.kb), and the baseline, a 3-nearest-neighbour
    classifier on standardized features trained on the same campaign, all
    scored on the same held-out failures: class accuracy, localization,
    confusion matrix, time per diagnosis.
Targets (DESIGN.md §8): every stopping fault detected, 0 false alarms,
>= 97 % class accuracy, >= 95 % localization, <= 10 ms per diagnosis, better
than the baseline.
"""
from __future__ import annotations

import argparse
import random
import sys
import time

import numpy as np


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--train", type=int, default=300)
    ap.add_argument("--heldout", type=int, default=300)
    ap.add_argument("--nominal", type=int, default=100)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()

    from sklearn.neighbors import KNeighborsClassifier
    from sklearn.preprocessing import StandardScaler

    from recall.kb.diagnosis.diagnoser import Diagnoser, evaluate, induce, training_matrix
    from recall.repl.cmd_diagnose import cell_campaign

    t0 = time.perf_counter()
    campaign, monitor = cell_campaign()
    shipped = Diagnoser(campaign.engine, monitor=monitor)

    rng = random.Random(args.seed)
    alarms = []
    for k in range(args.nominal):
        plan = campaign.plan(rng, 0.3)
        ev, _ = campaign.run(plan, [], 3_000_000 + 1000 * args.seed + k, monitor)
        if ev is not None:
            alarms.append((k, ev.expectation))
    print(f"false alarms: {len(alarms)} in {args.nominal} nominal runs (seeds 3e6+; "
          f"{sum(len(campaign.plan(random.Random(i), 0.3).ops) for i in range(3)) // 3} ops a run on average)")
    for k, what in alarms[:5]:
        print(f"   run {k}: {what}")

    train = campaign.examples(args.train, args.seed, "train", monitor)
    held = campaign.examples(args.heldout, args.seed, "heldout", monitor)
    seen = sum(1 for ex in held if any(d.sensor != "controller" for d in ex.event.deviations))
    stopped = sum(1 for ex in held if not all(r.completed for r in ex.event.readings) or
                  any(d.sensor == "controller" for d in ex.event.deviations))
    print(f"held-out campaign: {len(held)} failures, {stopped} stopped an operation, all {len(held)} detected; "
          f"{seen} of them by the presence sensors or the envelope before the controller's own stop")
    kinds: dict[str, int] = {}
    for ex in held:
        kinds[ex.faults[0].split(":")[0]] = kinds.get(ex.faults[0].split(":")[0], 0) + 1
    print("   fault kinds: " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())))

    tree = Diagnoser(campaign.engine, induce(shipped.features, train, args.seed, {"command": "bench"}), monitor)

    class Knn(Diagnoser):
        def __init__(self) -> None:
            super().__init__(campaign.engine, shipped.model, monitor)
            X, y = training_matrix(self.features, train)
            self.scaler = StandardScaler().fit(X)
            self.knn = KNeighborsClassifier(n_neighbors=3).fit(self.scaler.transform(X), y)

        def classify(self, event):  # type: ignore[override]
            x = self.features.vector(event)
            p = self.knn.predict_proba(self.scaler.transform(x[None, :]))[0]
            j = int(np.argmax(p))
            return str(self.knn.classes_[j]), float(p[j]), x

    results = {"tree (this run's training)": evaluate(tree, held),
               "shipped model": evaluate(shipped, held),
               "baseline 3-NN": evaluate(Knn(), held)}
    print(f"\n{'classifier':<28} {'accuracy':>9} {'localization':>13} {'unknown':>8} {'ms/diag':>8} {'ms max':>7}")
    for name, s in results.items():
        j = s.to_json()
        print(f"{name:<28} {100 * s.accuracy:8.1f}% {100 * s.localization:12.1f}% {s.unknown:8d} "
              f"{j['ms_per_diagnosis']:8.2f} {j['ms_max']:7.2f}")
    j = results["shipped model"].to_json()
    print("\nconfusion (shipped model; rows truth, columns diagnosis):")
    for k, name in enumerate(j["classes"], 1):
        print(f"  {k} {name:<20} " + " ".join(f"{v:4d}" for v in j["confusion"][k - 1]))
    base = results["baseline 3-NN"]
    best = results["shipped model"]
    print(f"\nshipped model vs baseline: accuracy {best.accuracy / max(base.accuracy, 1e-9):.3f}x, "
          f"localization {best.localization / max(base.localization, 1e-9):.3f}x")
    print(f"wall {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
