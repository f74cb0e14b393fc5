"""A plan as a timeline of the cell's resources (`recall plan --render`).

One row per resource the plan uses -- each gripper on the flange, each pallet
in its pallet system, the fixture, each feeder -- with the task operations
placed in order (x is the operation's number) in the rows of the resources
they name, coloured by their class in the operator taxonomy (Fig. 6:
assemble, disassemble, pick, place, and nil for logistics). A light bar
shows when a resource is engaged in the planned states: the gripper
attached, the pallet presented, the fixture set, a part waiting in the
feeder.

Everything comes from the kb: which atoms are grippers, pallets, fixtures
and feeders (gripper/1, cell_pallet/2, product_fixture/2, feeder/1), the
operator classes (operator_class/2 of op_taxonomy.kb), and the states (the
planner's domain applied step by step).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from recall.kb.planning import fluent_for
from recall.lang import writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve
from recall.sim.output import write_replacing

KIND_ORDER = ("gripper", "pallet", "fixture", "feeder")
ENGAGED = {"gripper": ("current_tool", 1), "pallet": ("pallet_available", 0),
           "fixture": ("fixture_with_product", 0), "feeder": ("part_available_in_feeder", 1)}


@dataclass
class Row:
    name: str
    kind: str                                   # gripper, pallet, fixture or feeder
    label: str
    marks: list[tuple[int, str, str]] = field(default_factory=list)   # (op number, class, text)
    spans: list[tuple[int, int]] = field(default_factory=list)
    # engaged by op a (0: from the start) until op b ends it (or the plan ends)


@dataclass
class Timeline:
    rows: list[Row]
    classes: list[str]                          # operator classes, in the taxonomy's order
    length: int
    title: str


def _atoms(engine: Any, goal: str, var: str = "X") -> list[str]:
    return [writeq(s[var]) for s in engine.solve_text(goal)]


def resources(engine: Any) -> dict[str, tuple[str, str]]:
    """name -> (kind, row label) of every resource the kb knows."""
    out: dict[str, tuple[str, str]] = {}
    for t in _atoms(engine, "gripper(X)"):
        out[t] = ("gripper", f"{t} on the flange")
    for s in engine.solve_text("cell_pallet(X, PS)"):
        out[writeq(s["X"])] = ("pallet", f"{writeq(s['X'])} in {writeq(s['PS'])}")
    for f in _atoms(engine, "product_fixture(_, X)"):
        out[f] = ("fixture", f"{f} (fixture)")
    for f in _atoms(engine, "feeder(X)"):
        out[f] = ("feeder", f"{f} (feeder)")
    return out


def operator_classes(engine: Any) -> list[str]:
    """The taxonomy's classes of operators, in the order the kb lists them."""
    seen: list[str] = []
    for c in _atoms(engine, "get_value(X, isa, abstract_operator)"):
        if c not in seen:
            seen.append(c)
    return seen


def op_class(engine: Any, op: Any) -> str:
    c = Var()
    for _ in engine.run(Struct("operator_class", (op, c))):
        return writeq(deref(c))
    return "other"


# What a tool change says in its gripper's row (else its box is blank).
TOOL_MARKS = {"get_tool": "get", "store_tool": "store"}


def mark_text(op: Any, kind: str, objects: set[str]) -> str:
    """What a mark says: the component of an (dis)assembly; in a gripper's
    row, `get` or `store` for a tool change; in a pallet's or a feeder's
    row, the object the operation takes or brings (`objects`: the objects
    of the states around it)."""
    op = deref(op)
    if type(op) is not Struct:
        return ""
    if kind == "gripper" and op.name in TOOL_MARKS:
        return TOOL_MARKS[op.name]
    names = [writeq(resolve(a)) for a in op.args]
    if op.name in ("assemble", "disassemble") and len(names) > 3:
        return names[3]
    if kind in ("pallet", "feeder"):
        return next((n for n in names if n in objects), "")
    return ""


def timeline(engine: Any, domain: Any, initial: Any, steps: list[Any], title: str) -> Timeline:
    """The timeline of a plan (planner steps) from `initial`."""
    known = resources(engine)
    rows: dict[str, Row] = {}
    states = [initial]
    for step in steps:
        states.append(domain.apply(states[-1], step))
    typed = fluent_for(engine, "type")
    for i, step in enumerate(steps, 1):
        op = deref(step.op)
        args = [deref(a) for a in op.args] if type(op) is Struct else []
        cls = op_class(engine, op)
        objects = {writeq(f.args[0]) for st in states[i - 1:i + 1] for f in st.facts
                   if type(f) is Struct and f.name == typed}
        for a in args:
            if type(a) is Atom and a.name in known:
                kind, label = known[a.name]
                row = rows.setdefault(a.name, Row(a.name, kind, label))
                row.marks.append((i, cls, mark_text(op, kind, objects)))
    for row in rows.values():
        fluent, pos = ENGAGED[row.kind]
        start = None
        for i, st in enumerate(states):
            on = any(type(f) is Struct and f.name == fluent and len(f.args) > pos and
                     writeq(f.args[pos]) == row.name for f in st.facts)
            if on and start is None:
                start = i
            elif not on and start is not None:
                row.spans.append((start, i))
                start = None
        if start is not None:
            row.spans.append((start, len(states) - 1))
    ordered = sorted(rows.values(), key=lambda r: (KIND_ORDER.index(r.kind), r.name))
    classes = operator_classes(engine)
    for r in ordered:
        for _, c, _ in r.marks:
            if c not in classes:
                classes.append(c)
    return Timeline(ordered, classes, len(steps), title)


def save_timeline(tl: Timeline, path: str) -> None:
    """Draw the timeline to a PNG (matplotlib, headless)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    palette = plt.get_cmap("tab10")
    colour = {c: palette(k % 10) for k, c in enumerate(tl.classes)}
    n = max(tl.length, 1)
    fig, ax = plt.subplots(figsize=(max(8.0, 0.2 * n + 2.5), 0.55 * len(tl.rows) + 1.6))
    for y, row in enumerate(reversed(tl.rows)):
        for a, b in row.spans:
            ax.add_patch(Rectangle((a - 0.5, y - 0.38), b - a + 1, 0.76, color="0.9", zorder=0, linewidth=0))
        for i, cls, text in row.marks:
            ax.add_patch(Rectangle((i - 0.42, y - 0.3), 0.84, 0.6, facecolor=colour[cls], edgecolor="0.2",
                                   linewidth=0.5, zorder=2))
            if text:
                ax.text(i, y, text, rotation=90, ha="center", va="center", fontsize=6.5, zorder=3,
                        color="white" if cls != "nil" else "black")
    ax.set_yticks(range(len(tl.rows)))
    ax.set_yticklabels([r.label for r in reversed(tl.rows)], fontsize=8)
    ax.set_ylim(-0.6, len(tl.rows) - 0.4)
    ax.set_xlim(0.4, n + 0.6)
    step = 1 if n <= 30 else 5
    ax.set_xticks([1] + list(range(step, n + 1, step)) if step > 1 else list(range(1, n + 1)))
    ax.tick_params(axis="x", labelsize=8)
    ax.set_xlabel("task operation (plan order); grey: the resource engaged", fontsize=8)
    ax.grid(axis="x", alpha=0.25, zorder=1)
    ax.set_title(tl.title, fontsize=10)
    used = [c for c in tl.classes if any(m[1] == c for r in tl.rows for m in r.marks)]
    fig.legend(handles=[Patch(facecolor=colour[c], edgecolor="0.2", label=c) for c in used],
               loc="lower center", ncol=len(used) + 1, fontsize=8, frameon=False,
               title="operator class (Fig. 6)", title_fontsize=8)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    try:
        write_replacing(path, lambda tmp: fig.savefig(tmp, dpi=110))
    finally:
        plt.close(fig)
