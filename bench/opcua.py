"""Benchmark: the same supervised products in-process and over loopback OPC UA.

One `recall cell serve` subprocess (the cell in a process of its own, as a
controller would be); each product is given its faults and seed through the
server's Simulation.Configure, then supervised by the same Supervisor code
on the adapter, after the same product in-process. Reported per product and
in total: the supervised wall time both ways and its ratio, the latency of
the Execute call (median and p99; the in-process `execute` beside it), the
link's own round trip (Sensors, no physics), the supervisor's overhead (the
share of the wall time outside the cell's operations), and the CPU time
both ways (over OPC UA: the supervisor's process and the server's, which a
machine shared with other work does not inflate as it does wall time). The
reports of the two runs must agree (time fields aside), else the figures
mean nothing.

--campaign N also runs `recall campaign --products N --seed S` in-process
and over OPC UA (on the same server) and prints both learning curves
(operator interventions per product), completed and crashes, and whether
the two reports are equal, time fields aside.

    python bench/opcua.py [--repeat N] [--campaign N [--seed S] [--faults KINDS] [--no-products]]
Targets (issue 25): wall time over OPC UA <= 1.3x in-process; a campaign of
10 products with faults: all completed, 0 crashes, the in-process curve.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from recall.kb.supervision import Supervisor
from recall.repl.cell_wiring import CellWiring
from recall.sim.opcua.client import OpcUaCell

PRODUCTS = [("cranfield", 1, []), ("cranfield", 2, ["defective:peg_o3@self", "collision:op=12"]),
            ("gearbox", 3, []), ("cranfield", 5, ["defective:sp1@cb1"])]
TIMES = {"wall_seconds", "physics_seconds", "recovery_seconds", "planning_seconds", "supervisor_overhead",
         "recovery_seconds_by", "planning_seconds_by", "store"}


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


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a running process (Linux /proc; None elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return None


def products(wiring: CellWiring, remote: OpcUaCell, server_pid: int, repeat: int) -> None:
    here_all: list[float] = []
    there_all: list[float] = []
    walls = [0.0, 0.0]
    cpu = [0.0, 0.0, 0.0]           # in-process; over OPC UA: this process, the server
    server_cpu = True
    print(f"{'product':<10}{'seed':>5}{'faults':>7}{'in-process s':>14}{'OPC UA s':>10}{'ratio':>7}"
          f"{'ops':>6}{'overhead in/UA':>16}")
    for problem, seed, faults in PRODUCTS:
        for _ in range(repeat):
            local = wiring.cell(wiring.faults(faults, problem), seed)
            c0 = time.process_time()
            a, wa, ca = supervise(wiring, local, problem)
            cpu[0] += time.process_time() - c0
            remote.configure(faults, seed)
            c0, s0 = time.process_time(), cpu_seconds(server_pid)
            b, wb, cb = supervise(wiring, remote, problem)
            cpu[1] += time.process_time() - c0
            s1 = cpu_seconds(server_pid)
            if s0 is None or s1 is None:
                server_cpu = False
            else:
                cpu[2] += s1 - s0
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
    ms = 1000.0
    print(f"total: in-process {walls[0]:.3f} s, OPC UA {walls[1]:.3f} s, ratio {walls[1] / walls[0]:.2f} "
          f"(target <= 1.3); the reports agree")
    if server_cpu:
        print(f"cpu: in-process {cpu[0]:.3f} s; OPC UA {cpu[1] + cpu[2]:.3f} s (supervisor {cpu[1]:.3f} + cell "
              f"server {cpu[2]:.3f}), ratio {(cpu[1] + cpu[2]) / cpu[0]:.2f}")
    print(f"execute: in-process median {ms * statistics.median(here_all):.2f} ms p99 {ms * pct(here_all, .99):.2f} "
          f"ms; over OPC UA median {ms * statistics.median(there_all):.2f} ms p99 "
          f"{ms * pct(there_all, .99):.2f} ms ({len(there_all)} calls)")
    print(f"link round trip (Sensors, no physics): median {ms * statistics.median(link):.2f} ms, "
          f"p99 {ms * pct(link, .99):.2f} ms")


def campaign(n: int, seed: int, kinds: str | None, url: str) -> bool:
    """The campaign in-process and on the served cell; True if the reports agree."""
    reports = []
    faults = ["--faults", kinds] if kinds else []
    for where in ([], ["--cell", url]):
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-m", "recall", "campaign", "--products", str(n), "--seed", str(seed),
                            *faults, "--json", *where], capture_output=True, text=True)
        wall = time.perf_counter() - t0
        if not r.stdout.strip():
            raise SystemExit(f"recall campaign {' '.join(where)} exited {r.returncode}: {r.stderr.strip()[-500:]}")
        reports.append(json.loads(r.stdout))
        d = reports[-1]
        print(f"campaign {'over OPC UA' if where else 'in-process '}: {d['completed']}/{d['products']} completed, "
              f"{d['crashes']} crashes, interventions by product {d['interventions_by_product']} (exit "
              f"{r.returncode}, {wall:.1f} s)")
    equal = timeless(reports[0]) == timeless(reports[1])
    same_curve = reports[0]["interventions_by_product"] == reports[1]["interventions_by_product"]
    print(f"campaign: the learning curves are {'equal' if same_curve else 'DIFFERENT'}; the whole reports "
          f"(time fields aside) are {'equal' if equal else 'DIFFERENT'}")
    return equal


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs of each product each way (default 1)")
    ap.add_argument("--campaign", type=int, metavar="N", help="also compare a campaign of N products both ways")
    ap.add_argument("--seed", type=int, default=1, help="the campaign's seed (default 1)")
    ap.add_argument("--faults", metavar="KINDS", help="the campaign's fault kinds (recall campaign --faults)")
    ap.add_argument("--no-products", action="store_true", help="with --campaign: only the campaign")
    args = ap.parse_args()
    if args.no_products and not args.campaign:
        ap.error("--no-products needs --campaign N")
    serve = subprocess.Popen([sys.executable, "-m", "recall", "cell", "serve", "--port", "0", "--json"],
                             stdout=subprocess.PIPE, text=True)
    try:
        url = json.loads(serve.stdout.readline())["url"]
        if not args.no_products:
            remote = OpcUaCell(url, 30)
            try:
                products(CellWiring([]), remote, serve.pid, args.repeat)
            finally:
                remote.close()
        if args.campaign and not campaign(args.campaign, args.seed, args.faults, url):
            raise SystemExit(1)
    finally:
        serve.terminate()
        serve.wait(20)


if __name__ == "__main__":
    main()
