"""Did two versions of recall search alike? Compares two `bench/search_speed.py
DIR --json` outputs situation by situation: nodes expanded and generated,
plan length, solved, proved optimal and what solved it, guided and unguided
(times are left out: they are the machine's, not the search's).

    python bench/search_speed.py DIR --json > before.json   # on one version
    python bench/search_speed.py DIR --json > after.json    # on the other
    python bench/same_searches.py before.json after.json

Exit 0 when every situation searched alike, 1 otherwise (the differences printed).
"""
from __future__ import annotations

import argparse
import json
import sys
from typing import Any

COMPARED = ("expanded", "generated", "length", "solved", "optimal", "solved_by")


def searches(path: str) -> dict[str, dict[str, Any]]:
    with open(path, encoding="utf-8") as f:
        rows = json.load(f)["rows"]
    return {row["name"]: {run: {k: row[run].get(k) for k in COMPARED} for run in ("guided", "unguided")}
            for row in rows}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    args = ap.parse_args(argv)
    a, b = searches(args.before), searches(args.after)
    only = sorted(set(a) ^ set(b))
    differ = sorted(name for name in set(a) & set(b) if a[name] != b[name])
    for name in differ:
        for run in ("guided", "unguided"):
            if a[name][run] != b[name][run]:
                print(f"{name} {run}: {a[name][run]} -> {b[name][run]}")
    for name in only:
        print(f"{name}: only in {'the first' if name in a else 'the second'}")
    print(f"{len(set(a) & set(b))} situations compared, guided and unguided: {len(differ)} searched differently, "
          f"{len(only)} in one file only")
    return 1 if differ or only else 0


if __name__ == "__main__":
    sys.exit(main())
