"""Supervised campaigns: products in a row on one episode store, one random
fault per product across every fault kind of the simulator, for several seeds.

Prints, per seed and over all seeds, against the targets of the supervisor:
  * products completed (every mate sensor on)            target >= 99 %
  * crashes                                               target 0
  * belief == presence sensors after every recovery       target all
  * interventions (planner as the expert) vs the (failed-op, diagnosis)
    families met                                          target <=
  * later failures of a demonstrated family recovered from episodes
                                                          target >= 90 %
  * supervisor overhead: the wall time not spent in the cell's physics, as a
    share of the supervised wall time (the peer measured in the same run is
    the simulator itself)                                 target <= 20 %
  * detection and diagnosis against the injected truth, recoveries by
    episode / operator / planner, recovery times;
  * the median time to a recovery plan (diagnosis to steps) and to the cell
    recovered, by who recovered, and episode / planner   target <= 0.2
    (issue 21; the time to the cell recovered includes the same motions).

    python bench/campaign.py                         # 100 products, seeds 1 and 2, all kinds
    python bench/campaign.py --products 30 --seeds 3 4 5 --faults defective,slip
    python bench/campaign.py --json                  # one JSON object per seed, then the totals
    python bench/campaign.py --faults-per-product 2 3   # K faults per product, each K in turn (default 1)
    python bench/campaign.py --kb tests/data/plug.kb --kb tests/data/plug_layout.kb --problem plug \
        --products 20 --faults-per-product 2           # a product of one's own (kb files after the shipped kb)

The machine may be shared: wall-time shares are noisy; every figure here is
measured within one run. Products not completed are listed with their fault
and why, so misses can be looked at.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path


def run_seed(args: argparse.Namespace, seed: int, wiring, kinds, k: int = 1, problem: str = "cranfield") -> dict:
    from recall.kb.episodes.store import EpisodeStore
    from recall.kb.supervision.campaign import SupervisedCampaign
    from recall.lang import writeq
    from recall.repl.cell_wiring import demonstrator_for, fired, plan_names

    def make_cell(specs, s, plan):
        return wiring.cell(wiring.faults(specs, problem, plan_names([writeq(op) for op in plan])), s)

    store = Path(tempfile.mkdtemp(prefix=f"recall-bench-{seed}-")) / "episodes.sqlite"
    with EpisodeStore(store) as st:
        camp = SupervisedCampaign(make_cell, fired, wiring.engine, st, demonstrator_for(args.operator, False), kinds,
                                  problem, faults_per_product=k)
        t0 = time.perf_counter()

        def progress(info: dict) -> None:
            if not args.json:
                print(f"\r  seed {seed}: product {info['product']}/{info['of']} {info['fault']:<40}"
                      f" {'ok' if info['completed'] else 'NOT completed'}   ", end="", file=sys.stderr, flush=True)

        report = camp.run(args.products, seed, progress)
        if not args.json:
            print(file=sys.stderr)
        data = report.to_json()
        data["seed"] = seed
        data["problem"] = problem
        data["faults_per_product"] = k
        data["bench_wall_seconds"] = round(time.perf_counter() - t0, 2)
        data["physics_seconds"] = round(sum(p.result.physics_seconds for p in report.products if p.result), 3)
        data["supervised_seconds"] = round(sum(p.result.wall_seconds for p in report.products if p.result), 3)
        data["misses"] = [{"product": p.index, "faults": p.faults, "why": (p.result.stopped if p.result else p.crashed)}
                          for p in report.products if not p.completed]
        data["intervention_total"] = sum(data["interventions_by_product"])
        return data


def summary(rows: list[dict]) -> dict:
    tot = {k: sum(r[k] for r in rows) for k in ("products", "completed", "no_recovery", "failures", "faults_acted",
                                                "detected", "diagnosis_correct", "crashes", "intervention_total",
                                                "families", "failures_during_recoveries")}
    tot["later"] = [sum(r["later_failures_from_episodes"][0] for r in rows),
                    sum(r["later_failures_from_episodes"][1] for r in rows)]
    tot["repeats"] = [sum(r["later_repeated_failures"][0] for r in rows),
                      sum(r["later_repeated_failures"][1] for r in rows)]
    tot["belief"] = [sum(r["belief_matches_after_recoveries"][0] for r in rows),
                     sum(r["belief_matches_after_recoveries"][1] for r in rows)]
    tot["physics_seconds"] = sum(r["physics_seconds"] for r in rows)
    tot["supervised_seconds"] = sum(r["supervised_seconds"] for r in rows)
    tot["recovered_by"] = {k: sum(r["recovered_by"][k] for r in rows) for k in rows[0]["recovered_by"]}
    rs = [x for r in rows for x in r["recovery_seconds"]]
    tot["recovery_seconds_median"] = round(statistics.median(rs), 3) if rs else None
    tot["recovery_seconds_max"] = round(max(rs), 3) if rs else None
    # the time to a recovery plan (diagnosis to steps) and to the cell
    # recovered, by who recovered: an episode against the planner (issue 21)
    times: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        for run in r["runs"]:
            for f in run["failures"]:
                by = times.setdefault(f["recovered_by"] or "none", {"planning": [], "recovery": []})
                by["planning"].append(f["planning_seconds"])
                by["recovery"].append(f["recovery_seconds"])
    tot["seconds_by"] = {by: {k: (len(v), round(statistics.median(v), 4)) for k, v in t.items() if v}
                         for by, t in times.items()}
    return tot


def pct(a: float, b: float) -> str:
    return f"{100 * a / b:.1f} %" if b else "n/a"


def print_seed(r: dict) -> None:
    n = r["products"]
    later, later_n = r["later_failures_from_episodes"]
    ok, m = r["belief_matches_after_recoveries"]
    overhead = 1 - r["physics_seconds"] / r["supervised_seconds"] if r["supervised_seconds"] else 0.0
    print(f"seed {r['seed']}, {r['faults_per_product']} fault(s) per product: completed {r['completed']}/{n} "
          f"({pct(r['completed'], n)}), stopped as no recovery exists {r['no_recovery']}, crashes {r['crashes']}, "
          f"belief==sensors after {ok}/{m} recoveries")
    print(f"   failures {r['failures']} ({r['failures_during_recoveries']} during a recovery); faults that acted {r['faults_acted']}: detected {r['detected']}, "
          f"diagnosed {r['diagnosis_correct']}; recovered by {r['recovered_by']}")
    print(f"   interventions {r['intervention_total']} for {r['families']} families met; later failures of a "
          f"demonstrated family from episodes {later}/{later_n} ({pct(later, later_n)})")
    print(f"   supervisor overhead {100 * overhead:.1f} % of {r['supervised_seconds']:.1f} s supervised "
          f"(physics {r['physics_seconds']:.1f} s); wall {r['bench_wall_seconds']:.1f} s")
    for miss in r["misses"]:
        print(f"   not completed: product {miss['product']} {', '.join(miss['faults'])}: {miss['why']}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--products", type=int, default=100)
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--faults", default="all", help="fault kinds (default all)")
    ap.add_argument("--operator", default="planner", help="the expert (default planner)")
    ap.add_argument("--faults-per-product", type=int, nargs="+", default=[1], metavar="K",
                    help="faults per product (each K >= 1 in turn; default 1)")
    ap.add_argument("--kb", action="append", default=[], metavar="FILE",
                    help="consult FILE after the shipped kb (repeatable): a product of one's own, say")
    ap.add_argument("--problem", metavar="NAME",
                    help="the problem (product) to run (default: the kb's default problem, cranfield)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if min(args.faults_per_product) < 1:
        ap.error("--faults-per-product: every K must be at least 1")

    from recall.kb.supervision.campaign import CampaignError, parse_kinds
    from recall.lang import RecallError
    from recall.repl.cell_wiring import CellWiring

    try:
        kinds = parse_kinds(args.faults)
        wiring = CellWiring(args.kb)        # the kb files' products are checked as they load
        problem = wiring.problem(args.problem)
    except (CampaignError, RecallError) as e:
        ap.error(str(e))
    for k in args.faults_per_product:
        rows = []
        for seed in args.seeds:
            r = run_seed(args, seed, wiring, kinds, k, problem)
            rows.append(r)
            if args.json:
                print(json.dumps({key: v for key, v in r.items() if key != "runs"}))
            else:
                print_seed(r)
        t = summary(rows)
        if args.json:
            print(json.dumps({"total": t, "faults_per_product": k, "problem": problem}))
        else:
            print_total(args, t, k, problem)
    return 0


def print_total(args: argparse.Namespace, t: dict, k: int, problem: str = "cranfield") -> None:
    n = t["products"]
    overhead = 1 - t["physics_seconds"] / t["supervised_seconds"] if t["supervised_seconds"] else 0.0
    print(f"\nall seeds ({', '.join(map(str, args.seeds))}), {n} {problem} products, faults {args.faults}, {k} per "
          f"product, expert {args.operator}:")
    print(f"  completed               {t['completed']}/{n} = {pct(t['completed'], n)}    (target >= 99 %)")
    print(f"  stopped, no recovery    {t['no_recovery']}                (exit 5: a part truly missing)")
    print(f"  failures in recoveries  {t['failures_during_recoveries']}")
    print(f"  crashes                 {t['crashes']}                (target 0)")
    print(f"  belief == sensors       {t['belief'][0]}/{t['belief'][1]} recoveries   (target all)")
    print(f"  interventions           {t['intervention_total']} for {t['families']} families met "
          f"(per seed; target interventions <= families)")
    print(f"  later from episodes     {t['later'][0]}/{t['later'][1]} = {pct(*t['later'])}   (target >= 90 %)")
    rep_hit, rep_n = t["repeats"]
    rest = [t["later"][0] - rep_hit, t["later"][1] - rep_n]
    print(f"                          of which {rep_n} are a failure back right after its recovery (a foreign "
          f"object that stayed: the retry the episode gives fails, the kb's remedy removes it);")
    print(f"                          the other later failures: {rest[0]}/{rest[1]} = {pct(*rest)} from episodes")
    print(f"  supervisor overhead     {100 * overhead:.1f} % of the supervised wall time  (target <= 20 %)")
    print(f"  detection / diagnosis   {t['detected']}/{t['faults_acted']} detected, {t['diagnosis_correct']}/"
          f"{t['faults_acted']} diagnosed correctly")
    print(f"  recovered by            {t['recovered_by']}")
    print(f"  recovery time           median {t['recovery_seconds_median']} s, max {t['recovery_seconds_max']} s")
    by = t["seconds_by"]
    for what, label in (("planning", "to a recovery plan"), ("recovery", "to the cell recovered")):
        medians = ", ".join(f"{who} {by[who][what][1]:.4f} s (of {by[who][what][0]})" for who in sorted(by)
                            if what in by[who])
        print(f"  median time {label:<21} {medians}")
        if "episode" in by and "planner" in by and by["planner"][what][1]:
            ratio = by["episode"][what][1] / by["planner"][what][1]
            print(f"    episode / planner     {ratio:.2f}" + ("   (target <= 0.2)" if what == "planning" else ""))


if __name__ == "__main__":
    sys.exit(main())
