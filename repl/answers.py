"""Answer text the way SWI-Prolog 9's top level prints it, and clause text
the way its `portray_clause/1` and `listing/1` do.

Answers: bindings of the query's variables, grouped when several variables
have the same value (`X = Y, Y = 1`), one group per line (`,\\n` between
groups). Variables whose name starts with `_` are not shown (unless the
`toplevel_print_anon` flag is `true`), but their names are still used to
write unbound variables. Other unbound variables print as `_` when they occur
once in the answer and as `_A`, `_B`, ... when they occur more than once.
"""
from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from recall.lang.operators import OpTable
from recall.lang.terms import Atom, PString, Struct, Var, deref, is_acyclic, term_equal
from recall.lang.writer import Writer, format_atom


class SpacedWriter(Writer):
    """writeq with SWI's `spacing(next_argument)`: `f(a, b)`, `[1, 2|T]`, `(a, b)`."""

    def __init__(self, *args: Any, **kw: Any) -> None:
        super().__init__(*args, spacing=True, **kw)


class CycleSafeWriter(SpacedWriter):
    """A SpacedWriter for cyclic terms (unification has no occurs check, so
    `X = f(X)` makes one): a subterm that is its own ancestor is written as
    the name of a query variable bound to it (`X = f(X)`), else as `...`."""

    def __init__(self, *args: Any, struct_names: dict[int, str] | None = None, **kwargs: Any) -> None:
        super().__init__(*args, cycle_names=struct_names or {}, **kwargs)


def is_cyclic(t: Any) -> bool:
    """Whether `t` contains itself."""
    return not is_acyclic(t)


def term_text(term: Any, ops: OpTable | None = None, var_names: dict[int, str] | None = None,
              priority: int = 1200, struct_names: dict[int, str] | None = None) -> str:
    if struct_names is not None:
        w: SpacedWriter = CycleSafeWriter(True, ops, var_names=var_names, struct_names=struct_names)
    else:
        w = SpacedWriter(True, ops, var_names=var_names)
    w.out = []
    w.write(term, priority)
    return "".join(w.out)


def _walk_vars(terms: Iterable[Any], cyclic: bool = False) -> list[Var]:
    """Unbound variables of `terms`, one entry per occurrence, depth-first
    (for cyclic terms each compound is visited once)."""
    out: list[Var] = []
    for t in terms:
        stack = [t]
        seen: set[int] = set()
        while stack:
            x = deref(stack.pop())
            if type(x) is Var:
                out.append(x)
            elif type(x) is Struct:
                if cyclic:
                    if id(x) in seen:
                        continue
                    seen.add(id(x))
                stack.extend(reversed(x.args))
    return out


def _letter_names(used: set[str]) -> Iterable[str]:
    i = 0
    while True:
        letter = chr(ord("A") + i % 26)
        suffix = "" if i < 26 else str(i // 26)
        name = f"_{letter}{suffix}"
        i += 1
        if name not in used:
            yield name


def format_answer(varnames: dict[str, Var], ops: OpTable | None = None,
                  show_anon: bool = False) -> str:
    """The bindings of one answer as SWI prints them, or "true" when there are none.

    The result has no final `.`/` ;`: the caller adds what follows."""
    names = [(n, v) for n, v in varnames.items() if n != "_"]

    def visible(name: str) -> bool:
        return show_anon or not name.startswith("_")

    cyclic = any(is_cyclic(v) for _n, v in names)
    # Group the names by value: variables by identity, other terms by ==
    # (by identity only when some value is cyclic: == would not terminate).
    var_groups: dict[int, list[str]] = {}
    groups: list[tuple[str, Any, list[str]]] = []     # (kind, value, member names)
    for name, v in names:
        val = deref(v)
        if type(val) is Var:
            members = var_groups.get(id(val))
            if members is None:
                members = var_groups[id(val)] = []
                groups.append(("var", val, members))
            members.append(name)
            continue
        if not visible(name):
            continue
        for kind, value, members in groups:
            if kind == "term" and (value is val if cyclic else term_equal(value, val)):
                members.append(name)
                break
        else:
            groups.append(("term", val, [name]))

    # Names of unbound variables: the last query name sharing it, else _A.../_.
    var_names: dict[int, str] = {}
    for kind, value, members in groups:
        if kind == "var":
            var_names[id(value)] = members[-1]
    # A variable group of one name is a variable left unbound: not shown.
    shown = [(k, val, m) for k, val, m in groups
             if any(visible(n) for n in m) and (k == "term" or len(m) > 1)]
    occurrences = _walk_vars((val for k, val, _m in shown if k == "term"), cyclic)
    struct_names: dict[int, str] | None = None
    if cyclic:
        struct_names = {}
        for _k, val, members in shown:
            if type(val) is Struct:
                struct_names.setdefault(id(val), members[0])
    counts: dict[int, int] = {}
    for x in occurrences:
        counts[id(x)] = counts.get(id(x), 0) + 1
    fresh = _letter_names(set(varnames))
    for x in occurrences:
        if id(x) in var_names:
            continue
        var_names[id(x)] = next(fresh) if counts[id(x)] > 1 else "_"

    lines = []
    for kind, value, members in shown:
        vis = [n for n in members if visible(n)]
        if kind == "var":
            chain = vis if vis[-1] == var_names[id(value)] else vis + [var_names[id(value)]]
            lines.append(", ".join(f"{a} = {b}" for a, b in zip(chain, chain[1:])))
            continue
        parts = [f"{a} = {b}" for a, b in zip(vis, vis[1:])]
        parts.append(f"{vis[-1]} = {term_text(value, ops, var_names, 699, struct_names)}")
        lines.append(", ".join(parts))
    return ",\n".join(lines) if lines else "true"


def answer_bindings(varnames: dict[str, Var], ops: OpTable | None = None,
                    show_anon: bool = False) -> dict[str, str]:
    """One answer as {name: writeq text}, for --json: every visible variable
    that is bound (a variable bound to another names it by the first query
    name sharing it), unbound ones left out; cyclic values write safely."""
    names = [(n, v) for n, v in varnames.items() if n != "_"]
    first: dict[int, str] = {}
    for name, v in names:
        val = deref(v)
        if type(val) is Var:
            first.setdefault(id(val), name)
    cyclic = any(is_cyclic(v) for _n, v in names)
    struct_names: dict[int, str] | None = {} if cyclic else None
    if struct_names is not None:
        for name, v in names:
            if type(deref(v)) is Struct:
                struct_names.setdefault(id(deref(v)), name)
    shown = [(name, deref(v)) for name, v in names
             if (show_anon or not name.startswith("_"))
             and not (type(deref(v)) is Var and first[id(deref(v))] == name)]
    var_names = dict(first)
    fresh = _letter_names(set(varnames))
    for x in _walk_vars((val for _n, val in shown), cyclic):
        if id(x) not in var_names:
            var_names[id(x)] = next(fresh)
    return {name: term_text(val, ops, var_names, 1200, struct_names) for name, val in shown}


# ---------------------------------------------------------------------------
# portray_clause/1 and listing/1

def _clause_var_names(terms: Iterable[Any]) -> dict[int, str]:
    occurrences = _walk_vars(terms)
    counts: dict[int, int] = {}
    for x in occurrences:
        counts[id(x)] = counts.get(id(x), 0) + 1
    names: dict[int, str] = {}
    i = 0
    for x in occurrences:
        if id(x) in names:
            continue
        if counts[id(x)] == 1:
            names[id(x)] = "_"
        else:
            names[id(x)] = chr(ord("A") + i % 26) + ("" if i < 26 else str(i // 26))
            i += 1
    return names


_CONTROL = {(",", 2), (";", 2), ("->", 2), ("*->", 2), ("|", 2)}


def _is_control(t: Any) -> bool:
    t = deref(t)
    return type(t) is Struct and (t.name, len(t.args)) in _CONTROL


class ClausePortrayer:
    """Lays out a clause body as SWI's portray_clause does: one goal a line,
    4-space indent, `(   If\\n->  Then\\n;   Else\\n)` blocks."""

    def __init__(self, ops: OpTable | None, names: dict[int, str]) -> None:
        self.ops = ops
        self.names = names

    def text(self, t: Any, priority: int = 999) -> str:
        return term_text(t, self.ops, self.names, priority)

    def body(self, t: Any, indent: int) -> str:
        """A goal sequence at column `indent` (the first line is not indented)."""
        t = deref(t)
        goals = []
        while type(t) is Struct and t.name == "," and len(t.args) == 2:
            goals.append(t.args[0])
            t = deref(t.args[1])
        goals.append(t)
        pad = " " * indent
        return (",\n" + pad).join(self.goal(g, indent) for g in goals)

    def goal(self, g: Any, indent: int) -> str:
        g = deref(g)
        pad = " " * indent
        if type(g) is Struct and (g.name, len(g.args)) in {(";", 2), ("->", 2), ("*->", 2), ("|", 2)}:
            return "(   " + self.disjunction(g, indent) + "\n" + pad + ")"
        if type(g) is Struct and g.name == "\\+" and len(g.args) == 1:
            inner = deref(g.args[0])
            if _is_control(inner):
                return "\\+ ( " + self.body(inner, indent + 5) + "\n" + pad + "   )"
            return "\\+ " + self.text(inner, 900)
        if (type(g) is Struct and g.args and g.name not in (self.ops.infix if self.ops else {})
                and any(_is_control(a) for a in g.args)):
            head = format_atom(g.name, True) + "("
            col = indent + len(head)
            cpad = " " * col
            parts = []
            for a in g.args:
                if _is_control(a):
                    parts.append("( " + self.body(a, col + 2) + "\n" + cpad + ")")
                else:
                    parts.append(self.text(a))
            return head + (",\n" + cpad).join(parts) + ")"
        return self.text(g, 999)

    def disjunction(self, g: Any, indent: int) -> str:
        """The inside of a `(   ...  )` block: branches separated by `;   `."""
        g = deref(g)
        pad = " " * indent
        if type(g) is Struct and g.name in (";", "|") and len(g.args) == 2:
            return (self.disjunction_branch(g.args[0], indent) + "\n" + pad + ";   "
                    + self.disjunction(g.args[1], indent))
        return self.disjunction_branch(g, indent)

    def disjunction_branch(self, g: Any, indent: int) -> str:
        g = deref(g)
        pad = " " * indent
        if type(g) is Struct and g.name in ("->", "*->") and len(g.args) == 2:
            arrow = "->  " if g.name == "->" else "*-> "
            return (self.body(g.args[0], indent + 4) + "\n" + pad + arrow
                    + self.body(g.args[1], indent + 4))
        return self.body(g, indent + 4)


def portray_clause(term: Any, ops: OpTable | None = None) -> str:
    """`portray_clause/1`'s text for a clause (with the final `.` and newline)."""
    term = deref(term)
    names = _clause_var_names([term])
    p = ClausePortrayer(ops, names)
    if type(term) is Struct and term.name == ":-" and len(term.args) == 2:
        head, body = term.args
        if type(deref(body)) is Atom and deref(body).name == "true":
            return p.text(head, 1199) + ".\n"
        return p.text(head, 1199) + " :-\n    " + p.body(body, 4) + ".\n"
    if type(term) is Struct and term.name == ":-" and len(term.args) == 1:
        goal = term.args[0]
        return ":- " + (p.body(goal, 3) if _is_control(goal) else p.text(goal, 1199)) + ".\n"
    return p.text(term, 1199) + ".\n"


__all__ = ["SpacedWriter", "term_text", "format_answer", "answer_bindings", "portray_clause", "PString"]
