"""The heuristic as a choice: unguided recovery of the shipped situations with each.

    python bench/heuristics.py                    # kb/situations/*.kb, every heuristic
    python bench/heuristics.py --only peg --heuristics kb,ff --budget 5000
    python bench/heuristics.py --json

For each situation and heuristic (kb.planning.heuristics: kb, ff, add,
blind) the complete search alone, as `recall recover S.kb --unguided
--heuristic H` runs it: solved, optimal (as proved), nodes expanded, the
search's seconds (grounding and the kb load left out), the plan's length
and the initial estimate. The machine may be shared: read the ratios.
"""
from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from recall.kb.episodes.service import recover_situation, situation_from_file  # noqa: E402
from recall.kb.planning.heuristics import HEURISTICS  # noqa: E402


def run(path: Path, heuristic: str, budget: int) -> dict:
    engine, domain, situation = situation_from_file(str(path))
    result, _ = recover_situation(engine, domain, situation, None, guided=False, budget=budget, heuristic=heuristic)
    return {"situation": path.stem, "heuristic": heuristic, "solved": result.solved,
            "unsolvable": result.unsolvable, "optimal": result.optimal, "expanded": result.expanded,
            "search_seconds": round(result.search_seconds, 3), "length": result.length if result.solved else None,
            "estimate": result.initial_estimate}


def table(rows: list[dict]) -> str:
    cols = ("situation", "heuristic", "solved", "optimal", "expanded", "search_seconds", "length", "estimate")
    head = ("situation", "h", "solved", "optimal", "expanded", "search s", "length", "h0")
    cells = [[("unsolvable" if c == "solved" and r["unsolvable"] else
               "-" if r[c] is None else str(r[c])) for c in cols] for r in rows]
    widths = [max(len(h), *(len(x[i]) for x in cells)) for i, h in enumerate(head)]
    line = lambda xs: "  ".join(x.ljust(w) for x, w in zip(xs, widths))
    return "\n".join([line(head), line(["-" * w for w in widths])] + [line(x) for x in cells])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dir", default=str(ROOT / "kb" / "situations"), help="situation files (default: the shipped)")
    ap.add_argument("--only", help="situations whose name matches this regex")
    ap.add_argument("--heuristics", default=",".join(HEURISTICS), help="comma-separated (default: all)")
    ap.add_argument("--budget", type=int, default=20_000, help="node budget per search (default 20000)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    names = args.heuristics.split(",")
    bad = [h for h in names if h not in HEURISTICS]
    if bad:
        ap.error(f"unknown heuristic {', '.join(bad)} (choose from {', '.join(HEURISTICS)})")
    paths = sorted(p for p in Path(args.dir).glob("*.kb") if not args.only or re.search(args.only, p.stem))
    rows = []
    for path in paths:
        for h in names:
            rows.append(run(path, h, args.budget))
            if not args.json:
                print(f"{path.stem} {h}: done", file=sys.stderr)
    print(json.dumps(rows, indent=2) if args.json else table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
