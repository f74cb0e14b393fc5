"""Nominal planning benchmark: recall's A* against Fast Downward and pyperplan.

    python bench/plan.py [--cap SECONDS] [--factors 1,2,4] [--no-peers]

All planners run in this process's machine, one after the other, on the same
problem: recall on the kb, the peers on recall's own PDDL export (`recall
pddl`): Fast Downward `--alias lama-first` and `--search 'astar(lmcut())'`
(ADL export; astar(lmcut()) on the --strips export, since lmcut takes no axioms), pyperplan greedy best-first with hFF (--strips export). A peer
that is not installed is reported as such (pip install up-fast-downward
pyperplan -- they are not project dependencies). Each peer has a wall-time
cap (--cap, default 120 s). Wall times are whole-process for the peers
(parse, translate, search); for recall both the search alone and the whole
run (kb load + search, in a fresh process) are given.

The scaling series plans kb-generated Cranfield-like products with 2x and 4x
the spacer pegs and lock pins (tests/kb/product_gen.py; same operators).
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def fd_script() -> str | None:
    for base in sys.path:
        for p in glob.glob(os.path.join(base, "up_fast_downward", "downward", "fast-downward.py")):
            return p
    return None


def run_recall(problem: str, kb_files: list[str]) -> dict:
    code = ("import json,sys,time;t=time.perf_counter();from recall.kb.planning.planner import plan_problem, validate, domain_for;from recall.kb.load import load_engine;"
            f"e=load_engine({kb_files!r});t1=time.perf_counter();r=plan_problem({problem!r}, engine=e);"
            "d=domain_for(e);v=validate(d,%r,r.plan).ok;" % problem +
            "print(json.dumps(dict(r.to_json(), load=t1-t, total=time.perf_counter()-t, valid=v)))")
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=child_env())
    wall = time.perf_counter() - t
    if out.returncode != 0:
        return {"planner": "recall A*", "error": out.stderr[-300:]}
    d = json.loads(out.stdout.strip().splitlines()[-1])
    return {"planner": "recall A*", "length": d["length"], "expanded": d["expanded"], "search": d["seconds"],
            "wall": wall, "load": d["load"], "optimal": d["optimal"], "valid": d["valid"]}


def child_env() -> dict:
    """The measured processes' environment: bytecode caching on, as in an
    installed package (with PYTHONDONTWRITEBYTECODE every Python program --
    recall and FD's translator alike -- recompiles its modules each run)."""
    env = dict(os.environ)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def run_cli(argv: list[str]) -> tuple[float, str]:
    """`recall ARGV` as a whole process: wall seconds and stdout."""
    t = time.perf_counter()
    out = subprocess.run([sys.executable, "-m", "recall", *argv], capture_output=True, text=True,
                         cwd=tempfile.gettempdir(), env=child_env())
    return time.perf_counter() - t, out.stdout


def run_fd(name: str, args: list[str], dom: Path, prob: Path, cap: float, problem: str, kb_files: list[str]) -> dict:
    script = fd_script()
    if script is None:
        return {"planner": name, "error": "not installed (pip install up-fast-downward)"}
    work = Path(tempfile.mkdtemp(prefix="fd_"))
    t = time.perf_counter()
    try:
        cmd = [sys.executable, script, *args, str(dom), str(prob)] if args[0] == "--alias" else \
            [sys.executable, script, str(dom), str(prob), *args]      # --search goes after the files
        out = subprocess.run(cmd, cwd=work, capture_output=True, text=True, timeout=cap, env=child_env())
    except subprocess.TimeoutExpired:
        return {"planner": name, "error": f"no plan within the {cap:.0f} s cap"}
    wall = time.perf_counter() - t
    plan_file = work / "sas_plan"
    if not plan_file.exists():
        return {"planner": name, "error": f"no plan (exit {out.returncode})", "wall": wall}
    lines = plan_file.read_text().splitlines()
    exp = re.findall(r"Expanded (\d+) state", out.stdout)
    return {"planner": name, "length": sum(1 for x in lines if x.startswith("(")), "wall": wall,
            "expanded": int(exp[-1]) if exp else None, "valid": _validate(lines, problem, kb_files)}


def run_pyperplan(dom: Path, prob: Path, cap: float, problem: str, kb_files: list[str]) -> dict:
    exe = shutil.which("pyperplan")
    if exe is None:
        return {"planner": "pyperplan gbf hFF", "error": "not installed (pip install pyperplan)"}
    t = time.perf_counter()
    try:
        out = subprocess.run([exe, "-H", "hff", "-s", "gbf", str(dom), str(prob)], capture_output=True,
                             text=True, timeout=cap)
    except subprocess.TimeoutExpired:
        return {"planner": "pyperplan gbf hFF", "error": f"no plan within the {cap:.0f} s cap"}
    wall = time.perf_counter() - t
    soln = Path(str(prob) + ".soln")
    if not soln.exists():
        return {"planner": "pyperplan gbf hFF", "error": "no plan", "wall": wall}
    lines = soln.read_text().splitlines()
    exp = re.findall(r"(\d+) Nodes expanded", out.stderr + out.stdout)
    return {"planner": "pyperplan gbf hFF", "length": sum(1 for x in lines if x.startswith("(")), "wall": wall,
            "expanded": int(exp[-1]) if exp else None, "valid": _validate(lines, problem, kb_files)}


_ENGINES: dict = {}


def _validate(lines: list[str], problem: str, kb_files: list[str]) -> bool:
    from recall.kb.load import load_engine
    from recall.kb.planning.pddl import plan_from_pddl
    from recall.kb.planning.planner import domain_for, validate
    key = tuple(kb_files)
    if key not in _ENGINES:
        _ENGINES[key] = domain_for(load_engine(kb_files))
    return validate(_ENGINES[key], problem, plan_from_pddl(lines)).ok


def export(problem: str, kb_files: list[str], outdir: Path, strips: bool) -> tuple[Path, Path]:
    from recall.kb.load import load_engine
    from recall.kb.planning.pddl import write_pddl
    return write_pddl(load_engine(kb_files), problem, str(outdir), strips=strips)


def fmt(x, nd=2):
    return "-" if x is None else (f"{x:.{nd}f}" if isinstance(x, float) else str(x))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cap", type=float, default=120.0, help="wall-time cap per peer run (s)")
    ap.add_argument("--factors", default="1,2,4", help="scaling series (peg/pin multipliers)")
    ap.add_argument("--no-peers", action="store_true", help="recall only")
    ap.add_argument("--peers-on-scaled", action="store_true", help="run lama-first on the scaled products too")
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="recall_bench_"))
    adl_dom, adl_prob = export("cranfield", [], tmp / "adl", False)
    st_dom, st_prob = export("cranfield", [], tmp / "strips", True)
    rows = [run_recall("cranfield", [])]
    run_cli(["plan", "--json"])                      # warm the caches
    wall, out = run_cli(["plan", "--json"])
    try:
        d = json.loads(out)
        rows.append({"planner": "recall plan (CLI)", "length": d["length"], "expanded": d["expanded"],
                     "search": d["seconds"], "wall": wall, "optimal": d["optimal"], "valid": True, "load": 0.0})
    except (json.JSONDecodeError, KeyError):
        rows.append({"planner": "recall plan (CLI)", "error": "no JSON"})
    qwall, _ = run_cli(["query", "true"])
    if not args.no_peers:
        rows.append(run_fd("FD lama-first", ["--alias", "lama-first"], adl_dom, adl_prob, args.cap, "cranfield", []))
        rows.append(run_fd("FD astar(lmcut())", ["--search", "astar(lmcut())"], st_dom, st_prob, args.cap,
                           "cranfield", []))
        rows.append(run_pyperplan(st_dom, st_prob, args.cap, "cranfield", []))
    base = rows[0].get("wall")
    print("Cranfield (17 components), same machine, one run; warm caches")
    print(f"start-up: recall query true {qwall:.2f} s whole process")
    print(f"{'planner':22} {'length':>6} {'expanded':>9} {'wall s':>8} {'search s':>9} {'wall/recall':>11}  note")
    for r in rows:
        if "error" in r and "length" not in r:
            print(f"{r['planner']:22} {'-':>6} {'-':>9} {fmt(r.get('wall')):>8} {'-':>9} {'-':>11}  {r['error']}")
            continue
        ratio = r["wall"] / base if base else None
        note = []
        if r.get("optimal"):
            note.append("optimal")
        note.append("valid" if r.get("valid") else "INVALID")
        if r["planner"].startswith("recall"):
            note.append(f"kb load {r['load']:.2f} s")
        print(f"{r['planner']:22} {r['length']:>6} {fmt(r.get('expanded')):>9} {fmt(r['wall']):>8} "
              f"{fmt(r.get('search')):>9} {fmt(ratio):>11}  {', '.join(note)}")

    print()
    print("Scaling: kb-generated Cranfield-like products (same operators)")
    print(f"{'product':16} {'components':>10} {'length':>6} {'expanded':>9} {'search s':>9} {'wall s':>8}"
          + ("  lama-first len / wall s" if args.peers_on_scaled else ""))
    from tests.kb.product_gen import components, cranfield_spec, kb_text
    for f in [int(x) for x in args.factors.split(",") if x]:
        spec = cranfield_spec(f)
        files = []
        if f != 1:
            p = tmp / f"{spec.product}.kb"
            p.write_text(kb_text(spec))
            files = [str(p)]
        r = run_recall(spec.problem, files)
        extra = ""
        if args.peers_on_scaled and not args.no_peers:
            d, pr = export(spec.problem, files, tmp / f"adl_{f}", False)
            l = run_fd("FD lama-first", ["--alias", "lama-first"], d, pr, args.cap, spec.problem, files)
            extra = f"  {fmt(l.get('length'))} / {fmt(l.get('wall'))}" + (f" ({l['error']})" if "error" in l else "")
        if "error" in r:
            print(f"{spec.product:16} {len(components(spec)):>10}  error: {r['error']}")
            continue
        print(f"{spec.product:16} {len(components(spec)):>10} {r['length']:>6} {r['expanded']:>9} "
              f"{fmt(r['search']):>9} {fmt(r['wall']):>8}{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
