"""Transitive closure: recall's tables (bottom up and top down) beside SWI-Prolog's
tabling, clingo and pyDatalog, in the same run.

    python bench/datalog.py                       # chain of 200, random graph of 300 nodes
    python bench/datalog.py --nodes 300 --edges 395 --chain 300 --repeat 3

Graphs: a chain 0 -> 1 -> ... -> n-1 (n(n-1)/2 answers) and a random graph
(--nodes, --edges, --seed), each closed by a left-recursive and a
right-recursive `path/2`. Times are of the query alone (the best of
--repeat), taken inside each system: `findall(X-Y, path(X, Y), L)` after
loading, for recall on a fresh engine each time (no table kept; the
top-down tables once, within --top-down-limit inferences); swipl's
`statistics(cputime)` around the same findall; clingo's ground+solve;
pyDatalog's query. The answer sets are compared with swipl's. clingo and
pyDatalog are benchmark peers, not dependencies (pip install clingo
pyDatalog); a peer that is missing is reported as such.
Targets (issue 23): the random graph with ~20,000 answers <= 10x swipl's
tabled time, and faster than pyDatalog.

The ground task (--problems, default cranfield gearbox): the planner's relaxed
reachability, the Datalog program kb.planning.reachability writes from the
operator frames, evaluated by recall -- written, consulted and evaluated
bottom up; and kept, as the planner keeps it: consulted once, each state's
facts consulted in place of the last -- beside the Python fixpoint of
kb.planning.grounding on the same initial state, and the same program in
swipl (tabled) and clingo; then the whole grounding (fixpoint and compiled
task) both ways. The target (issue 23): the planner's Datalog grounding
<= 1.5x the Python grounding.
"""
from __future__ import annotations

import argparse
import random
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RULES = {
    "left": "path(X, Y) :- path(X, Z), edge(Z, Y).\npath(X, Y) :- edge(X, Y).\n",
    "right": "path(X, Y) :- edge(X, Y).\npath(X, Y) :- edge(X, Z), path(Z, Y).\n",
}


def chain(n: int) -> list[tuple[int, int]]:
    return [(i, i + 1) for i in range(n - 1)]


def random_graph(n: int, m: int, seed: int) -> list[tuple[int, int]]:
    r = random.Random(seed)
    edges: set[tuple[int, int]] = set()
    while len(edges) < m:
        edges.add((r.randrange(n), r.randrange(n)))
    return sorted(edges)


def facts(edges: list[tuple[int, int]]) -> str:
    return "".join(f"edge(n{a}, n{b}).\n" for a, b in edges)


def run_recall(edges, rules: str, mode: str, repeat: int, limit: int = 0) -> tuple[float, set] | str:
    from recall.lang import Engine, InferenceLimitExceeded, PrologError
    from recall.lang.writer import writeq
    text = f":- table path/2{' as top_down' if mode == 'top_down' else ''}.\n" + facts(edges) + rules
    best, answers = float("inf"), set()
    for _ in range(repeat):
        e = Engine()
        e.consult_text(text, "closure.pl")
        e.inference_limit = limit
        t0 = time.perf_counter()
        try:
            sols = list(e.solve_text("findall(X-Y, path(X, Y), L)"))
        except PrologError as exc:       # top down: one nested machine per open call
            return str(exc).split(":")[-1].strip()
        except InferenceLimitExceeded:
            return f"> {limit:.0e}"

        best = min(best, time.perf_counter() - t0)
    from recall.lang.terms import to_list
    for pair in to_list(sols[0]["L"]):
        answers.add((writeq(pair.args[0]), writeq(pair.args[1])))
    return best, answers


def run_swipl(edges, rules: str, repeat: int) -> tuple[float, set] | None:
    swipl = shutil.which("swipl")
    if swipl is None:
        return None
    with tempfile.TemporaryDirectory() as d:
        prog = Path(d) / "closure.pl"
        prog.write_text(":- table path/2.\n" + facts(edges) + rules + f"""
main :- numlist(1, {repeat}, Ks),
        foldl([_, B0, B]>>(abolish_all_tables, statistics(cputime, T0), findall(X-Y, path(X, Y), L),
                           statistics(cputime, T1), T is T1 - T0, B is min(B0, T), nb_setval(last, L)), Ks, 1.0e9, Best),
        nb_getval(last, L), format("~w~n", [Best]), forall(member(X-Y, L), format("~w ~w~n", [X, Y])).
""")
        out = subprocess.run([swipl, "-g", "main", "-t", "halt", str(prog)], capture_output=True, text=True,
                             timeout=600).stdout.splitlines()
    return float(out[0]), {tuple(line.split()) for line in out[1:]}


def run_clingo(edges, repeat: int) -> tuple[float, int] | None:
    text = facts(edges) + "path(X, Y) :- edge(X, Y).\npath(X, Y) :- path(X, Z), edge(Z, Y).\n#show path/2.\n"
    return clingo_best(text, repeat)


def clingo_best(text: str, repeat: int) -> tuple[float, int] | None:
    """clingo's best ground+solve time of a program and how many atoms it shows; None without clingo."""
    try:
        import clingo
    except ImportError:
        return None
    best, count = float("inf"), 0
    for _ in range(repeat):
        t0 = time.perf_counter()
        ctl = clingo.Control(["--warn=none"])
        ctl.add("base", [], text)
        ctl.ground([("base", [])])
        shown: list[int] = []
        ctl.solve(on_model=lambda m: shown.append(len(m.symbols(shown=True))))
        best = min(best, time.perf_counter() - t0)
        count = shown[0] if shown else 0
    return best, count


def run_pydatalog(edges, repeat: int) -> tuple[float, int] | None:
    try:
        from pyDatalog import pyDatalog
    except ImportError:
        return None
    best, count = float("inf"), 0
    for _ in range(repeat):
        pyDatalog.clear()
        pyDatalog.create_terms("edge, path, X, Y, Z")
        for a, b in edges:
            pyDatalog.assert_fact("edge", f"n{a}", f"n{b}")
        pyDatalog.load("path(X, Y) <= edge(X, Y)\npath(X, Y) <= path(X, Z) & edge(Z, Y)")
        t0 = time.perf_counter()
        count = len(pyDatalog.ask("path(X, Y)").answers)
        best = min(best, time.perf_counter() - t0)
    return best, count


def clingo_text(prolog: str) -> str:
    """The reachability program in clingo's syntax: directives dropped,
    quoted atoms as strings, negation as `not`."""
    import re
    out = []
    for line in prolog.splitlines():
        if line.startswith(":-"):
            continue
        line = re.sub(r"'((?:[^'\\]|\\.)*)'", lambda m: '"' + m.group(1).replace('"', '\\"') + '"', line)
        out.append(line.replace("\\+ ", "not ").replace("[]", '"[]"'))
    return "\n".join(out) + "\n"


def ground_task_rows(problems: list[str], repeat: int) -> None:
    from recall.kb.load import load_engine
    from recall.kb.planning import reachability
    from recall.kb.planning.grounding import Grounder
    from recall.kb.planning.planner import domain_for, problem_of
    from recall.lang.writer import writeq
    engine = load_engine()
    domain = domain_for(engine)
    print(f"\n{'ground task':<12} {'facts':>6} {'ops':>5} {'clauses':>7} {'python s':>9} {'datalog s':>10} "
          f"{'kept s':>7} {'ratio':>6} {'swipl s':>8} {'clingo s':>9} {'ground py s':>11} {'ground dl s':>11} "
          f"{'ratio':>6}  same")

    def grounder():
        return Grounder(domain.engine, domain.operators, domain.fluents, domain.canon.positions)

    def best(fn):
        t = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            t = min(t, time.perf_counter() - t0)
        return t, out

    for name in problems:
        init, goal = problem_of(engine, domain, name)
        n = domain.new_objects(goal)
        t_py, py = best(lambda: grounder().reach(init.facts, n))
        t_dl, dl = best(lambda: reachability.reach(grounder(), init.facts, n))
        g = grounder()
        prog = reachability.program(g)
        text = prog.text(*g.prepare(init.facts, n))
        facts = {writeq(f) for f in py.reached.all()}
        same = facts == {writeq(f) for f in dl.reached.all()} and \
            {writeq(i) for i in py.order} == {writeq(i) for i in dl.order}
        ops = [r.head for r in prog.operators]
        swi = _swipl_reach(text.replace(" as bottom_up.", "."), ops, repeat)
        cl = _clingo_reach(clingo_text(text), ops, repeat)
        if swi is not None:
            same = same and swi[1] == len(py.order)
        if cl is not None:
            same = same and cl[1] == len(py.order)
        kept = reachability.Reachability(grounder())     # as the planner keeps it: consulted once
        t_kept, _ = best(lambda: kept.reach(grounder(), init.facts, n))
        t_gpy, task_py = best(lambda: grounder().ground(init.facts, n))
        t_gdl, task_dl = best(lambda: kept.ground(grounder(), init.facts, n))
        same = same and [writeq(f) for f in task_py.facts] == [writeq(f) for f in task_dl.facts] and \
            sorted(o.text() for o in task_py.ops) == sorted(o.text() for o in task_dl.ops)
        print(f"{name:<12} {len(facts):>6} {len(py.order):>5} {len(text.splitlines()):>7} {t_py:>9.4f} "
              f"{t_dl:>10.4f} {t_kept:>7.4f} {t_kept / t_py:>5.2f}x {(f'{swi[0]:.4f}' if swi else 'absent'):>8} "
              f"{(f'{cl[0]:.4f}' if cl else 'absent'):>9} {t_gpy:>11.4f} {t_gdl:>11.4f} {t_gdl / t_gpy:>5.2f}x  "
              f"{'yes' if same else 'NO'}")
    print("python: kb.planning.grounding's fixpoint; datalog: the program written, consulted and evaluated by "
          "recall's tables; kept: the program consulted once (as the planner keeps it), the state's facts "
          "consulted and the tables evaluated; ratio: kept / python; swipl: its tabled evaluation of the same "
          "program (query time, statistics(cputime)); clingo: ground+solve; ground: the fixpoint and the compiled "
          "task, python vs kept")


def _swipl_reach(text: str, ops: list[str], repeat: int) -> tuple[float, int] | None:
    """swipl's tabled time to every operator instance of the program, and their count."""
    swipl = shutil.which("swipl")
    if swipl is None:
        return None
    calls = ", ".join(f"aggregate_all(count, {op}{_open_call(text, op)}, N{i})" for i, op in enumerate(ops))
    total = " + ".join(f"N{i}" for i in range(len(ops)))
    with tempfile.TemporaryDirectory() as d:
        prog = Path(d) / "reach.pl"
        prog.write_text(text + f"""
run(T, C) :- abolish_all_tables, statistics(cputime, T0), {calls}, statistics(cputime, T1), T is T1 - T0, C is {total}.
main :- numlist(1, {repeat}, Ks), findall(T-C, (member(_, Ks), run(T, C)), L), aggregate_all(min(T), member(T-_, L), B),
        L = [_-C|_], format("~w ~w~n", [B, C]).
""")
        out = subprocess.run([swipl, "-g", "main", "-t", "halt", str(prog)], capture_output=True, text=True, timeout=600)
    try:
        t, c = out.stdout.split()
        return float(t), int(c)
    except ValueError:
        print(f"swipl failed: {out.stderr.strip()[:300]}", file=sys.stderr)
        return None


def _open_call(text: str, pred: str) -> str:
    import re
    m = re.search(rf"^:- table {pred}/(\d+)", text, re.M)
    n = int(m.group(1)) if m else 0
    return "(" + ", ".join("_" for _ in range(n)) + ")" if n else ""


def _clingo_reach(text: str, ops: list[str], repeat: int) -> tuple[float, int] | None:
    return clingo_best(text + "".join(f"#show {op}/{_arity(text, op)}.\n" for op in ops), repeat)


def _arity(text: str, pred: str) -> int:
    import re
    m = re.search(rf"^{pred}\(([^)]*)\)", text, re.M)
    return len(m.group(1).split(",")) if m else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--chain", type=int, default=200, help="chain length (default 200)")
    ap.add_argument("--nodes", type=int, default=300, help="random graph nodes (default 300)")
    ap.add_argument("--edges", type=int, default=395, help="random graph edges (default 395: ~20,000 answers)")
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs (default 3)")
    ap.add_argument("--problems", nargs="*", default=["cranfield", "gearbox"],
                    help="problems whose ground task is reached both ways (default cranfield gearbox; none: skip)")
    ap.add_argument("--top-down-limit", type=int, default=5_000_000, metavar="N",
                    help="inference limit of the (one) top-down run (default 5,000,000; 0: none)")
    args = ap.parse_args()
    graphs = {f"chain {args.chain}": chain(args.chain),
              f"random {args.nodes}/{args.edges}": random_graph(args.nodes, args.edges, args.seed)}
    print(f"{'graph':<18} {'rules':<6} {'answers':>8} {'bottom up s':>12} {'top down s':>11} {'swipl s':>9} "
          f"{'ratio':>7} {'clingo s':>9} {'pyDatalog s':>12}  same answers")
    for gname, edges in graphs.items():
        for rname, rules in RULES.items():
            bu, answers = run_recall(edges, rules, "auto", args.repeat)
            top = run_recall(edges, rules, "top_down", 1, args.top_down_limit)
            td, answers_td = top if isinstance(top, tuple) else (top, answers)
            swi = run_swipl(edges, rules, args.repeat)
            cl = run_clingo(edges, args.repeat) if rname == "left" else None
            pd = run_pydatalog(edges, 1) if rname == "left" else None
            same = answers == answers_td and (swi is None or answers == swi[1])
            counts = [c for c in (cl and cl[1], pd and pd[1]) if c]
            same = same and all(c == len(answers) for c in counts)
            print(f"{gname:<18} {rname:<6} {len(answers):>8} {bu:>12.4f} {(f'{td:.4f}' if isinstance(td, float) else td):>11} "
                  f"{(f'{swi[0]:.4f}' if swi else 'absent'):>9} {(f'{bu / swi[0]:.1f}x' if swi and swi[0] else '-'):>7} "
                  f"{(f'{cl[0]:.4f}' if cl else ('absent' if rname == 'left' else '-')):>9} "
                  f"{(f'{pd[0]:.4f}' if pd else ('absent' if rname == 'left' else '-')):>12}  {'yes' if same else 'NO'}")
    print("ratio: recall bottom up / swipl tabled, query time; the machine may be shared")
    if args.problems:
        ground_task_rows(args.problems, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
