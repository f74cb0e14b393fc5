"""Engine speed: naive reverse LIPS and classic programs, recall beside SWI-Prolog.

Run: python bench/engine.py [--nrev N] [--repeat K]

Both systems run bench/programs/engine_bench.pl in this same run; each times
its own goals (cpu and wall), so start-up is excluded on both sides. Naive
reverse of a 30-element list is 496 logical inferences per call. Targets:
recall's LIPS at least 1/30 of SWI-Prolog's (issue 22; DESIGN.md §7 says 1/50).
"""
from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from recall.lang import Engine  # noqa: E402

PROGRAM = ROOT / "bench" / "programs" / "engine_bench.pl"
NREV_INFERENCES = 496


def goals(nrev: int) -> list[tuple[str, str]]:
    return [
        ("nrev30", f"range(1, 30, L), nrev_loop({nrev}, L)"),
        ("queens8_all", "queens_all(8, _)"),
        ("zebra_x20", "zebra_loop(20)"),
        ("deriv_x2000", "deriv_loop(2000)"),
    ]


def time_recall(nrev: int, repeat: int) -> dict[str, float]:
    e = Engine()
    e.consult_file(str(PROGRAM))
    best: dict[str, float] = {}
    for _ in range(repeat):
        for name, goal in goals(nrev):
            t0 = time.perf_counter()
            e.once_text(goal)
            dt = time.perf_counter() - t0
            best[name] = min(dt, best.get(name, dt))
    return best


def time_swipl(nrev: int, repeat: int) -> dict[str, float] | None:
    swipl = shutil.which("swipl")
    if swipl is None:
        return None
    # SWI is ~100x faster: scale the nrev loop so its timing is not noise.
    scale = 100
    calls = " ,".join(f"time_goal({name}, ({goal}))" for name, goal in goals(nrev * scale))
    script = f"forall(between(1, {repeat}, _), ({calls}))"
    out = subprocess.run([swipl, "-q", "-g", script, "-t", "halt", str(PROGRAM)],
                         capture_output=True, text=True, check=True).stdout
    best: dict[str, float] = {}
    for line in out.splitlines():
        name, _cpu, wall = line.split()
        best[name] = min(float(wall), best.get(name, float(wall)))
    best["nrev30"] /= scale
    return best


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nrev", type=int, default=2000, help="naive reverse calls for recall (default 2000)")
    ap.add_argument("--repeat", type=int, default=3, help="best of K runs (default 3)")
    args = ap.parse_args()
    mine = time_recall(args.nrev, args.repeat)
    swi = time_swipl(args.nrev, args.repeat)
    lips = NREV_INFERENCES * args.nrev / mine["nrev30"]
    print(f"{'program':<14}{'recall s':>12}{'swipl s':>12}{'swipl/recall':>14}")
    for name, _ in goals(args.nrev):
        if name == "nrev30":
            r, s = mine[name], (swi[name] if swi else None)
        else:
            r, s = mine[name], (swi[name] if swi else None)
        ratio = f"{s / r:.4f}" if s else "-"
        print(f"{name:<14}{r:>12.4f}{(f'{s:.4f}' if s else '-'):>12}{ratio:>14}")
    print(f"\nrecall naive reverse: {lips:,.0f} LIPS")
    if swi:
        swi_lips = NREV_INFERENCES * args.nrev / swi["nrev30"]
        print(f"swipl  naive reverse: {swi_lips:,.0f} LIPS")
        print(f"ratio recall/swipl: 1/{swi_lips / lips:.1f}  (target: 1/30 or better, issue 22; DESIGN.md §7: 1/50)")
    else:
        print("swipl not found: install swi-prolog-nox to compare")
    return 0


if __name__ == "__main__":
    sys.exit(main())
