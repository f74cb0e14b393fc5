"""The house (DESIGN.md section 2): the import graph of lang/, kb/, sim/ and
repl/ -- function-local imports included -- has no circle, and runs one way:
repl -> kb -> lang, repl -> sim, and inside kb supervision -> episodes,
diagnosis -> planning -> the floor; repl reaches kb's wings through their
doors; kb/ keeps its own Python small."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"lang": "recall.lang", "kb": "recall.kb", "sim": "recall.sim", "repl": "recall.repl"}
WINGS = ("planning", "episodes", "diagnosis", "supervision")
# what each part of kb may import from kb (itself excluded); the floor is "kb"
KB_MAY_IMPORT = {
    "kb": set(),
    "planning": {"kb"},
    "diagnosis": {"kb", "planning"},
    "episodes": {"kb", "planning"},
    "supervision": {"kb", "planning", "episodes", "diagnosis"},
}


def _modules() -> dict[str, Path]:
    out = {}
    for folder, package in PACKAGES.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = list(path.relative_to(ROOT / folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([package, *parts])] = path
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """The project modules `name` imports anywhere in its text."""
    is_package = path.name == "__init__.py"
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = name.split(".") if is_package else name.split(".")[:-1]
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in MODULES else base)
    out = set()
    for target in found:
        while target and target not in MODULES:
            target = target.rpartition(".")[0]
        if target and target != name:
            out.add(target)
    return out


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        out.append(sorted(component))
    return out


def _part(module: str) -> str:
    """The kb part a recall.kb module belongs to: a wing, or "kb" for the floor."""
    rest = module.split(".")[2:]
    return rest[0] if rest and rest[0] in WINGS else "kb"


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_circle():
    assert _cycles(GRAPH) == []


@pytest.mark.parametrize("package,forbidden", [
    ("recall.lang", ("recall.kb", "recall.sim", "recall.repl")),
    ("recall.sim", ("recall.lang", "recall.kb", "recall.repl")),
    ("recall.kb", ("recall.sim", "recall.repl")),
])
def test_imports_run_one_way(package, forbidden):
    wrong = sorted((m, t) for m, ts in GRAPH.items() if m == package or m.startswith(package + ".")
                   for t in ts if t.startswith(forbidden))
    assert wrong == []


def test_kb_wings_import_downward_only():
    wrong = []
    for m, targets in GRAPH.items():
        if not m.startswith("recall.kb"):
            continue
        here = _part(m)
        for t in targets:
            if t.startswith("recall.kb") and _part(t) != here and _part(t) not in KB_MAY_IMPORT[here]:
                wrong.append((m, t))
    assert sorted(wrong) == []


def test_repl_enters_kb_by_its_doors():
    doors = {"recall.kb", *(f"recall.kb.{w}" for w in WINGS)}
    wrong = sorted((m, t) for m, ts in GRAPH.items() if m.startswith("recall.repl")
                   for t in ts if t.startswith("recall.kb") and t not in doors)
    assert wrong == []


def test_kb_holds_four_wings_and_a_small_floor():
    kb = ROOT / "kb"
    assert all((kb / w / "__init__.py").is_file() for w in WINGS)
    assert len(list(kb.glob("*.py"))) <= 10
