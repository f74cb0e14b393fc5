"""Benchmark: the same supervised products in-process and over loopback OPC UA.

One `recall cell serve` subprocess (the cell in a process of its own, as a
controller would be); each product is given its faults and seed through the
server's Simulation.Configure, then supervised by the same Supervisor code
on the adapter, after the same product in-process. Reported per product and
in total: the supervised wall time both ways and its ratio, the latency of
the Execute call (median and p99; the in-process `execute` beside it), the
link's own round trip (Sensors, no physics), and the supervisor's overhead
(the share of the wall time outside the cell's operations). The reports of
the two runs must agree (time fields aside), else the figures mean nothing:

    python bench/opcua.py [--repeat N]
Target (issue 25): wall time over OPC UA <= 1.3x in-process.
"""
from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from typing import Any

from recall.kb.supervision import Supervisor
from recall.repl.cell_wiring import CellWiring
from recall.sim.opcua.client import OpcUaCell

PRODUCTS = [("cranfield", 1, []), ("cranfield", 2, ["defective:peg_o3@self", "collision:op=12"]),
            ("gearbox", 3, []), ("cranfield", 5, ["defective:sp1@cb1"])]
TIMES = {"wall_seconds", "physics_seconds", "recovery_seconds", "planning_seconds"}


class Timed:
    """A cell whose execute calls are timed (the supervisor sees the cell unchanged)."""

    def __init__(self, cell: Any) -> None:
        self.cell = cell
        self.calls: list[float] = []

    def execute(self, op: Any) -> Any:
        t0 = time.perf_counter()
        try:
            return self.cell.execute(op)
        finally:
            self.calls.append(time.perf_counter() - t0)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.cell, name)


def timeless(d: Any) -> Any:
    if isinstance(d, dict):
        return {k: timeless(v) for k, v in d.items() if k not in TIMES}
    if isinstance(d, list):
        return [timeless(x) for x in d]
    return d


def supervise(wiring: CellWiring, cell: Any, problem: str) -> tuple[Any, float, list[float]]:
    timed = Timed(cell)
    sup = Supervisor(timed, engine=wiring.engine, problem=problem)
    from recall.kb.supervision import PlannerDemonstrator
    sup.demonstrator = PlannerDemonstrator(20_000)
    ops = sup.nominal_plan()
    t0 = time.perf_counter()
    result = sup.run(ops)
    return result, time.perf_counter() - t0, timed.calls


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs of each product each way (default 1)")
    args = ap.parse_args()
    wiring = CellWiring([])
    serve = subprocess.Popen([sys.executable, "-m", "recall", "cell", "serve", "--port", "0", "--json"],
                             stdout=subprocess.PIPE, text=True)
    try:
        url = json.loads(serve.stdout.readline())["url"]
        remote = OpcUaCell(url, 30)
        here_all: list[float] = []
        there_all: list[float] = []
        walls = [0.0, 0.0]
        print(f"{'product':<10}{'seed':>5}{'faults':>7}{'in-process s':>14}{'OPC UA s':>10}{'ratio':>7}"
              f"{'ops':>6}{'overhead in/UA':>16}")
        for problem, seed, faults in PRODUCTS:
            for _ in range(args.repeat):
                local = wiring.cell(wiring.faults(faults, problem), seed)
                a, wa, ca = supervise(wiring, local, problem)
                remote.configure(faults, seed)
                b, wb, cb = supervise(wiring, remote, problem)
                for f in a.failures:
                    f.truth = [s for i, s in local.fault_log if i == f.task_index]
                for f in b.failures:
                    f.truth = [s for i, s in remote.fault_log if i == f.task_index]
                if timeless(a.to_json()) != timeless(b.to_json()):
                    raise SystemExit(f"{problem} seed {seed}: the reports differ over OPC UA")
                here_all += ca
                there_all += cb
                walls[0] += wa
                walls[1] += wb
                print(f"{problem:<10}{seed:>5}{len(faults):>7}{wa:>14.3f}{wb:>10.3f}{wb / wa:>7.2f}{len(cb):>6}"
                      f"{100 * a.overhead:>9.1f}/{100 * b.overhead:.1f} %")
        link = []
        for _ in range(300):
            t0 = time.perf_counter()
            remote.presence()
            link.append(time.perf_counter() - t0)
        remote.close()
        ms = 1000.0
        print(f"total: in-process {walls[0]:.3f} s, OPC UA {walls[1]:.3f} s, ratio {walls[1] / walls[0]:.2f} "
              f"(target <= 1.3); the reports agree")
        print(f"execute: in-process median {ms * statistics.median(here_all):.2f} ms p99 {ms * pct(here_all, .99):.2f} "
              f"ms; over OPC UA median {ms * statistics.median(there_all):.2f} ms p99 "
              f"{ms * pct(there_all, .99):.2f} ms ({len(there_all)} calls)")
        print(f"link round trip (Sensors, no physics): median {ms * statistics.median(link):.2f} ms, "
              f"p99 {ms * pct(link, .99):.2f} ms")
    finally:
        serve.terminate()
        serve.wait(20)


if __name__ == "__main__":
    main()
