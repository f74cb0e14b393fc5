"""Start-up: whole-process wall time of short commands, recall beside SWI-Prolog and Fast Downward.

Run: python bench/startup.py [--repeat K]

For each command the runs of recall and of the peers are interleaved in this
same run (the machine is shared: only the ratios mean much). Peers:
`swipl -g true -t halt` (a Prolog system's start-up), `python -c pass`
(the interpreter's own floor) and, if up-fast-downward is installed, Fast
Downward lama-first's whole process (translate + search) on the same
problems as `recall recover shaft_lever` and `recall plan`, exported once
by `recall pddl` (issue 22: recall <= 1.0x lama-first on both). Also printed, per command: the total import
time (`python -X importtime`, top-level imports summed) and whether it
loaded any of the modules a command without a terminal UI must not need
(prompt_toolkit, rich, pymunk, recall.sim, matplotlib). Every command runs
warm: the first, unmeasured, run keeps the caches (the engine snapshot, the
parse and code caches, the ground tasks) that the measured runs read.
Targets (issue 22): `recall query true` <= 0.08 s, `recall recover` of a
situation of <= 16 operations <= 0.20 s.
"""
from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

from bench.plan import fd_script

RECALL = [sys.executable, "-m", "recall"]
SITUATION = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "kb", "situations", "shaft_lever.kb")
STORE = os.path.join(tempfile.gettempdir(), f"recall-startup-bench-{os.getuid()}.sqlite")
COMMANDS = {
    "recall query true": RECALL + ["query", "true"],
    "recall query --no-kb true": RECALL + ["query", "--no-kb", "true"],
    "recall run /dev/null -g true": RECALL + ["run", "/dev/null", "-g", "true"],
    "recall recover shaft_lever": RECALL + ["recover", SITUATION, "--store", STORE],
    "recall plan": RECALL + ["plan"],
    "recall --help": RECALL + ["--help"],
}
TARGETS = {"recall query true": 0.08, "recall recover shaft_lever": 0.20}
HEAVY = ("prompt_toolkit", "rich", "pymunk", "recall.sim", "matplotlib")


# Warm means Python's bytecode cache too: a PYTHONDONTWRITEBYTECODE left in
# the environment would have every run compile every module again.
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def wall(argv: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False, env=ENV)
    return time.perf_counter() - t0


def imports(argv: list[str]) -> tuple[float, list[str]]:
    """Total top-level import time (s) and the heavy modules imported."""
    r = subprocess.run([argv[0], "-X", "importtime", *argv[1:]], capture_output=True, text=True, env=ENV)
    total = 0.0
    heavy = set()
    for line in r.stderr.splitlines():
        if not line.startswith("import time:") or "cumulative" in line:
            continue
        _self_us, cumulative, name = line.split(":", 1)[1].split("|")
        module = name.strip()
        if not name[1:].startswith(" "):                # a top-level import: no indentation
            total += int(cumulative) / 1e6
        if module.split(".")[0] in HEAVY or module.startswith("recall.sim"):
            heavy.add(module.split(".")[0] if not module.startswith("recall.sim") else "recall.sim")
    return total, sorted(heavy)


def lama_peers(tmp: str) -> dict[str, list[str]]:
    """lama-first on recall's own PDDL export of the same two problems, each
    checked to find a plan once (a peer that fails fast would look fast);
    none when Fast Downward is not installed."""
    script = fd_script()
    if script is None:
        return {}
    peers = {}
    for name, extra in (("lama-first shaft_lever", ["--situation", SITUATION]), ("lama-first cranfield", [])):
        out = os.path.join(tmp, name.split()[-1])
        plan = os.path.join(out, "sas_plan")
        argv = [sys.executable, script, "--plan-file", plan, "--sas-file", os.path.join(out, "output.sas"),
                "--alias", "lama-first", os.path.join(out, "domain.pddl"), os.path.join(out, "problem.pddl")]
        exported = subprocess.run(RECALL + ["pddl", out, *extra], capture_output=True, env=ENV).returncode == 0
        if exported and subprocess.run(argv, capture_output=True, env=ENV, cwd=out).returncode == 0 \
                and os.path.exists(plan):
            peers[name] = argv
        else:
            print(f"{name}: no plan from Fast Downward; left out", file=sys.stderr)
    return peers


LAMA_OF = {"recall recover shaft_lever": "lama-first shaft_lever", "recall plan": "lama-first cranfield"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=15)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="recall-startup-") as tmp:
        report(args.repeat, lama_peers(tmp))


def report(repeat: int, lama: dict[str, list[str]]) -> None:
    peers = {"python -c pass": [sys.executable, "-c", "pass"]}
    if shutil.which("swipl"):
        peers["swipl -g true -t halt"] = ["swipl", "-g", "true", "-t", "halt"]
    runs = {**COMMANDS, **peers, **lama}
    for argv in runs.values():                       # warm the caches
        wall(argv)
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(repeat):
        for name, argv in runs.items():
            times[name].append(wall(argv))
    median = {name: statistics.median(t) for name, t in times.items()}
    print(f"{'command':34} {'median s':>9} {'/ python':>9} {'/ swipl':>8} {'imports s':>10}  heavy modules")
    swipl = median.get("swipl -g true -t halt")
    for name, argv in runs.items():
        total, heavy = imports(argv) if name in COMMANDS else (0.0, [])
        ratio_swipl = f"{median[name] / swipl:8.1f}" if swipl else "       -"
        print(f"{name:34} {median[name]:9.3f} {median[name] / median['python -c pass']:9.1f} {ratio_swipl} "
              f"{total:10.3f}  {', '.join(heavy) or '-'}")
    for name, target in TARGETS.items():
        got = median[name]
        print(f"\n{name}: {got:.3f} s (target {target:.2f} s warm: {'met' if got <= target else 'not met'})", end="")
    for name, peer in LAMA_OF.items():
        if peer in median:
            ratio = median[name] / median[peer]
            print(f"\n{name} / {peer}: {ratio:.2f} (target <= 1.0: {'met' if ratio <= 1.0 else 'not met'})", end="")
    if not lama:
        print("\nlama-first: not installed (pip install up-fast-downward)", end="")
    print(f"\nmachine shared, {repeat} interleaved runs each; python -c pass {median['python -c pass']:.3f} s")


if __name__ == "__main__":
    main()
