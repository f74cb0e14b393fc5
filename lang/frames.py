"""Frames in the manner of Golog, the frame engine of the paper (§2.2).

A frame has slots; a slot has an ordered list of values. Some slots are
*relations* (`isa`, `instance_of`, and any declared with new_relation/3):
their values name other frames, and a relation may be transitive and may
carry inheritance:

* exclusive -- the most specific value wins: a local value always beats an
  inherited one; among ancestors, the nearest (fewest links) wins, and ties
  between parents go to the parent listed first (breadth-first, left to
  right -- deterministic and documented, like a method resolution order);
* inclusive -- the values of the frame and of all its ancestors are merged,
  nearest first, without duplicates.

Demons are predicates attached to a slot: `if_needed` computes a value when
none is found; `if_added`, `if_removed` and `if_changed` run after an
update. A demon's own updates to the slot it watches never re-fire it.

Values are stored detached from any running query (copied, with the names of
their variables for printing) and handed out as fresh copies.
"""
from __future__ import annotations

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from .iso_errors import PrologThrow, existence_error, instantiation_error, type_error
from .reader import FrameText
from .record import Record
from .streams import output
from .terms import Atom, PString, Struct, Var, copy_term, count_variables, deref, resolve, to_list, variables_of
from .writer import Writer

if TYPE_CHECKING:
    from .machine import Machine

DEMON_KINDS = ("if_needed", "if_added", "if_removed", "if_changed")


class Value(Record):
    FIELDS = ("term", "names")

    def __init__(self, term: Any, names: dict[int, str]) -> None:
        self.term = term                # detached term; its variables are never bound
        self.names = names              # id(var) -> source name, for printing


class Relation(Record):
    FIELDS = ("name", "transitive", "inheritance")

    def __init__(self, name: str, transitive: bool = True, inheritance: str = "exclusive") -> None:
        self.name = name
        self.transitive = transitive
        self.inheritance = inheritance  # "exclusive", "inclusive" or "none"


class Frame(Record):
    FIELDS = ("name", "slots", "demons", "source")

    def __init__(self, name: str, slots: dict[str, list[Value]] | None = None,
                 demons: dict[tuple[str, str], str] | None = None, source: str | None = None) -> None:
        self.name = name
        self.slots: dict[str, list[Value]] = {} if slots is None else slots
        self.demons: dict[tuple[str, str], str] = {} if demons is None else demons   # (slot, kind) -> predicate
        self.source = source


def detach(term: Any, names: dict[str, Var] | None = None) -> Value:
    """A stored copy of `term`: bound variables resolved, the rest renamed,
    source names kept."""
    mapping: dict[int, Var] = {}
    copy = copy_term(resolve(term), mapping)
    printed: dict[int, str] = {}
    if names:
        for name, var in names.items():
            v = deref(var)
            if type(v) is Var and id(v) in mapping and name != "_":
                printed[id(mapping[id(v)])] = name
    return Value(copy, printed)


class FrameStore:
    def __init__(self, engine: Machine) -> None:
        self.engine = engine
        self.frames: dict[str, Frame] = {}
        self.relations: dict[str, Relation] = {
            "isa": Relation("isa", True, "exclusive"),
            "instance_of": Relation("instance_of", False, "exclusive"),
        }
        self.layouts: dict[str, list[str]] = {}     # slot -> comment labels for show_frame
        self._active: set[tuple[str, str, str]] = set()

    # -- structure ------------------------------------------------------------
    def names(self) -> list[str]:
        return sorted(self.frames)

    def slot_names(self) -> list[str]:
        return sorted({s for f in self.frames.values() for s in f.slots})

    def frame(self, name: str, create: bool = False) -> Frame:
        f = self.frames.get(name)
        if f is None:
            if not create:
                raise existence_error("frame", Atom(name))
            f = self.frames[name] = Frame(name)
        return f

    def new_frame(self, name: str) -> bool:
        if name in self.frames:
            return False
        self.frames[name] = Frame(name)
        return True

    def delete_frame(self, name: str) -> bool:
        return self.frames.pop(name, None) is not None

    def new_slot(self, frame: str, slot: str, value: Any = None, names: dict[str, Var] | None = None) -> None:
        f = self.frame(frame, create=True)
        f.slots.setdefault(slot, [])
        if value is not None:
            self.new_value(frame, slot, value, names)

    def new_relation(self, name: str, transitive: bool, inheritance: str) -> None:
        if inheritance not in ("exclusive", "inclusive", "none"):
            raise ValueError(inheritance)
        self.relations[name] = Relation(name, transitive, inheritance)

    def load_text_frame(self, item: FrameText, source: str) -> None:
        """A frame written in a file (show_frame's form) replaces any frame of that name."""
        f = Frame(item.name, source=source)
        for key, value, names in item.slots:
            key = deref(key)
            if type(key) is Struct and key.name in DEMON_KINDS and len(key.args) == 1:
                f.demons[(_atom_name(key.args[0]), key.name)] = _atom_name(value)
                continue
            f.slots.setdefault(_atom_name(key), []).append(detach(value, names))
        self.frames[item.name] = f

    # -- values ---------------------------------------------------------------
    def local_values(self, frame: str, slot: str) -> list[Value]:
        f = self.frames.get(frame)
        if f is None:
            return []
        return f.slots.get(slot, [])

    def parents(self, frame: str, mode: str) -> list[str]:
        """Frames `frame` inherits from directly through relations of `mode`."""
        out = []
        f = self.frames.get(frame)
        if f is None:
            return out
        for rel in self.relations.values():
            if rel.inheritance != mode:
                continue
            for v in f.slots.get(rel.name, []):
                t = deref(v.term)
                if type(t) is Atom and t.name not in out:
                    out.append(t.name)
        return out

    def ancestors(self, frame: str, mode: str) -> list[str]:
        """Breadth-first, parents in the order their links were written."""
        seen = {frame}
        order: list[str] = []
        queue = [frame]
        while queue:
            nxt = []
            for name in queue:
                for p in self.parents(name, mode):
                    if p not in seen:
                        seen.add(p)
                        order.append(p)
                        nxt.append(p)
            queue = nxt
        return order

    def inherited_values(self, frame: str, slot: str) -> list[tuple[Value, str]]:
        """The values `get_value` sees, each with the frame it comes from."""
        local = self.local_values(frame, slot)
        out: list[tuple[Value, str]] = [(v, frame) for v in local]
        if not local and slot not in self.relations:
            for ancestor in self.ancestors(frame, "exclusive"):
                vals = self.local_values(ancestor, slot)
                if vals:
                    out = [(v, ancestor) for v in vals]
                    break
        if slot not in self.relations:
            seen_terms = [v.term for v, _ in out]
            for ancestor in self.ancestors(frame, "inclusive"):
                for v in self.local_values(ancestor, slot):
                    if not any(_variant(v.term, t) for t in seen_terms):
                        out.append((v, ancestor))
                        seen_terms.append(v.term)
        return out

    def demon(self, frame: str, slot: str, kind: str) -> str | None:
        """A demon on the frame or, failing that, inherited exclusively."""
        for name in [frame] + self.ancestors(frame, "exclusive"):
            f = self.frames.get(name)
            if f is not None and (slot, kind) in f.demons:
                return f.demons[(slot, kind)]
        return None

    def new_value(self, frame: str, slot: str, value: Any, names: dict[str, Var] | None = None) -> None:
        f = self.frame(frame, create=True)
        stored = detach(value, names)
        f.slots.setdefault(slot, []).append(stored)
        self._fire(frame, slot, "if_added", (value,))

    def remove_value(self, frame: str, slot: str, value: Any) -> bool:
        f = self.frame(frame)
        vals = f.slots.get(slot, [])
        e = self.engine
        for i, v in enumerate(vals):
            mark = len(e.trail)
            if e.unify(copy_term(v.term), value):
                del vals[i]
                self._fire(frame, slot, "if_removed", (value,))
                return True
            e.undo_to(mark)
        return False

    def replace_value(self, frame: str, slot: str, old: Any, new: Any) -> bool:
        f = self.frame(frame)
        vals = f.slots.get(slot, [])
        e = self.engine
        for i, v in enumerate(vals):
            mark = len(e.trail)
            if e.unify(copy_term(v.term), old):
                vals[i] = detach(new)
                self._fire(frame, slot, "if_changed", (old, new))
                return True
            e.undo_to(mark)
        return False

    def _fire(self, frame: str, slot: str, kind: str, args: tuple) -> None:
        pred = self.demon(frame, slot, kind)
        if pred is None:
            return
        key = (frame, slot, kind)
        if key in self._active:
            return      # a demon never re-fires on its own change
        self._active.add(key)
        try:
            goal = Struct(pred, (Atom(frame), Atom(slot)) + tuple(args))
            self.engine.once(goal)
        finally:
            self._active.discard(key)

    # -- printing ---------------------------------------------------------------
    def show(self, name: str, inherited: bool = False) -> str:
        f = self.frame(name)
        lines = [f"Frame: {_atom_text(name)} {{"]
        for slot, values in f.slots.items():
            for v in values:
                lines.append(f"{_atom_text(slot)}: {self.format_value(slot, v)}")
        for (slot, kind), pred in f.demons.items():
            lines.append(f"{kind}({_atom_text(slot)}): {_atom_text(pred)}")
        if inherited:
            local = set(f.slots)
            inherited_slots: list[str] = []
            for ancestor in self.ancestors(name, "exclusive") + self.ancestors(name, "inclusive"):
                for slot in self.frames[ancestor].slots if ancestor in self.frames else []:
                    if slot not in local and slot not in inherited_slots and slot not in self.relations:
                        inherited_slots.append(slot)
            for slot in inherited_slots:
                for v, origin in self.inherited_values(name, slot):
                    lines.append(f"{_atom_text(slot)}: {self.format_value(slot, v)}"
                                 f"   % inherited from {_atom_text(origin)}")
        lines.append("}")
        return "\n".join(lines)

    def format_value(self, slot: str, value: Value) -> str:
        names = _print_names(value)
        writer = Writer(True, self.engine.ops, var_names=names, bare_args=True)
        labels = self.layouts.get(slot)
        items = to_list(value.term)
        text = writer.text(value.term)
        if items is None or (labels is None and len(text) <= 72):
            return text
        out = ["["]
        for i, item in enumerate(items):
            label = labels[i] if labels and i < len(labels) else ""
            sub = to_list(item)
            sep = "," if i < len(items) - 1 else " ]"
            if sub is not None and label:
                out.append(f"  [% {label}")
                for j, elem in enumerate(sub):
                    tail = "," if j < len(sub) - 1 else " ]"
                    out.append(f"    {writer.text(elem)}{tail}")
                if not sub:
                    out.append("    ]")          # the comment ends the line: close on the next
                out[-1] += sep if sep != " ]" else " ]"
            else:
                out.append(f"  {writer.text(item)}{sep}")
        return "\n".join(out)


def _print_names(value: Value) -> dict[int, str]:
    names = dict(value.names)
    counts = count_variables(value.term)
    used = set(names.values())
    k = 0
    for v in variables_of(value.term):
        if id(v) in names:
            continue
        if counts.get(id(v), 0) == 1:
            names[id(v)] = "_"
            continue
        while True:
            k += 1
            candidate = f"_G{k}"
            if candidate not in used:
                break
        names[id(v)] = candidate
    return names


def _variant(a: Any, b: Any) -> bool:
    from .writer import writeq
    return writeq(_numbered(a)) == writeq(_numbered(b))


def _numbered(t: Any) -> Any:
    mapping: dict[int, Var] = {}
    c = copy_term(t, mapping)
    for i, v in enumerate(variables_of(c)):
        v.ref = Struct("$VAR", (i,))
    return resolve(c)


def _atom_name(t: Any) -> str:
    t = deref(t)
    if type(t) is Atom:
        return t.name
    if type(t) is Var:
        raise instantiation_error()
    raise type_error("atom", t)


def _atom_text(name: str) -> str:
    from .writer import format_atom
    return format_atom(name, True)


# ---------------------------------------------------------------------------
# The Golog predicates.

def frame_store(engine: Machine) -> FrameStore:
    if engine.frames is None:
        engine.frames = FrameStore(engine)
    return engine.frames


def install(engine: Machine) -> None:
    det, nondet = engine.det, engine.nondet

    def store(e: Machine) -> FrameStore:
        return frame_store(e)

    det("new_frame", 1)(lambda e, a: store(e).new_frame(_atom_name(a[0])) or True)
    det("delete_frame", 1)(lambda e, a: store(e).delete_frame(_atom_name(a[0])))
    det("new_slot", 2)(lambda e, a: store(e).new_slot(_atom_name(a[0]), _atom_name(a[1])) or True)
    det("new_slot", 3)(lambda e, a: store(e).new_slot(_atom_name(a[0]), _atom_name(a[1]), a[2]) or True)
    det("new_value", 3)(lambda e, a: store(e).new_value(_atom_name(a[0]), _atom_name(a[1]), a[2]) or True)
    det("remove_value", 3)(lambda e, a: store(e).remove_value(_atom_name(a[0]), _atom_name(a[1]), a[2]))
    det("replace_value", 4)(lambda e, a: store(e).replace_value(_atom_name(a[0]), _atom_name(a[1]), a[2], a[3]))

    @det("new_relation", 3)
    def _(e: Machine, a: tuple) -> bool:
        transitive = _atom_name(a[1])
        if transitive not in ("transitive", "intransitive"):
            raise PrologThrow(Struct("error", (Struct("domain_error", (Atom("transitivity"), a[1])), Var())))
        try:
            store(e).new_relation(_atom_name(a[0]), transitive == "transitive", _atom_name(a[2]))
        except ValueError:
            raise PrologThrow(Struct("error", (Struct("domain_error", (Atom("inheritance"), a[2])), Var()))) from None
        return True

    @det("new_demon", 4)
    def _(e: Machine, a: tuple) -> bool:
        frame, slot, kind, pred = (_atom_name(x) for x in a)
        if kind not in DEMON_KINDS:
            raise PrologThrow(Struct("error", (Struct("domain_error", (Atom("demon_kind"), a[2])), Var())))
        store(e).frame(frame, create=True).demons[(slot, kind)] = pred
        return True

    @det("slot_layout", 2)
    def _(e: Machine, a: tuple) -> bool:
        labels = to_list(a[1])
        if labels is None:
            raise type_error("list", a[1])
        store(e).layouts[_atom_name(a[0])] = [_label_text(x) for x in labels]
        return True

    @nondet("is_frame", 1)
    def _(e: Machine, a: tuple) -> Iterator[bool]:
        f = deref(a[0])
        if type(f) is Atom:
            if f.name in store(e).frames:
                yield True
            return
        for name in list(store(e).frames):
            mark = len(e.trail)
            if e.unify(f, Atom(name)):
                yield True
            e.undo_to(mark)

    def _values(local: bool) -> Any:
        def impl(e: Machine, a: tuple) -> Iterator[bool]:
            s = store(e)
            frame_t, slot_t = deref(a[0]), deref(a[1])
            frames = [frame_t.name] if type(frame_t) is Atom else list(s.frames) if type(frame_t) is Var else None
            if frames is None:
                raise type_error("atom", frame_t)
            for frame in frames:
                f = s.frames.get(frame)
                if f is None:
                    continue
                if type(slot_t) is Atom:
                    slots = [slot_t.name]
                elif type(slot_t) is Var:
                    slots = list(f.slots) if local else _all_slots(s, frame)
                else:
                    raise type_error("atom", slot_t)
                for slot in slots:
                    if local:
                        found = [(v, frame) for v in s.local_values(frame, slot)]
                    else:
                        found = s.inherited_values(frame, slot)
                    for v, _origin in found:
                        mark = len(e.trail)
                        if e.unify(a[0], Atom(frame)) and e.unify(a[1], Atom(slot)) and \
                                e.unify(a[2], copy_term(v.term)):
                            yield True
                        e.undo_to(mark)
                    if not found and not local and type(slot_t) is Atom:
                        demon = s.demon(frame, slot, "if_needed")
                        if demon is not None:
                            goal = Struct(demon, (Atom(frame), Atom(slot), a[2]))
                            for _ in e.solutions(goal):
                                mark = len(e.trail)
                                if e.unify(a[0], Atom(frame)):
                                    yield True
                                e.undo_to(mark)
        return impl

    nondet("get_value", 3)(_values(False))
    nondet("get_local_value", 3)(_values(True))

    @nondet("related", 3)
    def _(e: Machine, a: tuple) -> Iterator[bool]:
        """related(Frame, Relation, Other): Other reachable through Relation
        (transitively if the relation is transitive)."""
        s = store(e)
        frame, rel = _atom_name(a[0]), _atom_name(a[1])
        relation = s.relations.get(rel)
        targets: list[str] = []
        queue = [frame]
        while queue:
            cur = queue.pop(0)
            for v in s.local_values(cur, rel):
                t = deref(v.term)
                if type(t) is Atom and t.name not in targets:
                    targets.append(t.name)
                    if relation is not None and relation.transitive:
                        queue.append(t.name)
        for t in targets:
            mark = len(e.trail)
            if e.unify(a[2], Atom(t)):
                yield True
            e.undo_to(mark)

    @det("send", 3)
    def _(e: Machine, a: tuple) -> bool:
        """send(Frame, Method, Args): call the predicate the method slot names
        with the frame and the arguments (a list is spread, anything else is one argument)."""
        s = store(e)
        frame, method = _atom_name(a[0]), _atom_name(a[1])
        found = s.inherited_values(frame, method)
        if not found:
            raise existence_error("method", Struct("/", (Atom(frame), Atom(method))))
        pred = deref(found[0][0].term)
        args = to_list(a[2])
        extra = tuple(args) if args is not None else (a[2],)
        goal = _add_args(pred, (Atom(frame),) + extra)
        return _call_keep(e, goal)

    @det("show_frame", 1)
    def _(e: Machine, a: tuple) -> bool:
        output(e).write(store(e).show(_atom_name(a[0])) + "\n")
        return True

    @det("show_frame", 2)
    def _(e: Machine, a: tuple) -> bool:
        mode = _atom_name(a[1])
        output(e).write(store(e).show(_atom_name(a[0]), inherited=mode == "inherited") + "\n")
        return True


def _call_keep(e: Machine, goal: Any) -> bool:
    """Run `goal` once and keep its bindings (the caller's query owns them)."""
    gen = e._machine(goal)
    for _ in gen:
        return True
    return False


def _add_args(pred: Any, extra: tuple) -> Any:
    pred = deref(pred)
    if type(pred) is Atom:
        return Struct(pred.name, extra)
    if type(pred) is Struct:
        return Struct(pred.name, pred.args + extra)
    raise type_error("callable", pred)


def _all_slots(s: FrameStore, frame: str) -> list[str]:
    slots = list(s.frames[frame].slots)
    for ancestor in s.ancestors(frame, "exclusive") + s.ancestors(frame, "inclusive"):
        for slot in s.frames[ancestor].slots if ancestor in s.frames else []:
            if slot not in slots and slot not in s.relations:
                slots.append(slot)
    return slots


def _label_text(t: Any) -> str:
    t = deref(t)
    if type(t) is Atom:
        return t.name
    if type(t) is PString:
        return t.value
    raise type_error("atom", t)
