"""Admissible estimates of the work left, computed on compact states.

The nominal estimate is planning.kb's cost_estimate/3 (the argument for its
admissibility is written there), compiled: the same counts and the same
memoized search over configurations, on the facts of a compact state
instead of a proof over the engine's overlay; tests check the two agree.
The recovery estimate extends it from "assemble what is missing" to "undo
what must come off, then assemble":

  * R, the components to remove: every assembled component whose object is
    defective or that the target does not want, and, closed under the
    precedences, every assembled component above one of them (a component
    comes off only when nothing after it is assembled);
  * M, the components to (re)assemble: the target's components not
    assembled, and those of R the target wants;
  * handling: every disassembly and every pick loads the robot, every
    assembly and every release (putdown, place in a pallet) unloads it, so
    #dis + #picks + held_before = #assemble + #releases + held_after. With
    #assemble >= |M| and F releases that are forced -- a defective object,
    an object whose every possible component needs one of R back first, an
    object held while something must come off -- and T objects short on
    the table (the target leaves sound objects of a part type there, and
    each gets there by a release), the handling operations are at least
    2|M| + 2 max(F, T) + held_after - held_before, and at least
    2|R| + held_before - held_after;
  * the feeds each part type still needs beyond its usable objects, for
    the assemblies, for the table and for the feeders the target has
    loaded (a part type short with no feeder is a dead end: no recovery
    exists, and `reason` says which part);
  * the fixture, if not set;
  * tool changes: the least number of configuration changes over all orders
    of the removals and assemblies that respect the precedences (a removal
    after the ones above it; an assembly after the ones it needs and after
    its own removal), by the same memoized search as cost_estimate's, on
    tools alone -- valid for every plan, since a (dis)assembly needs its
    part's tool -- and the pallet feeds and putaways the stock needs.

Everything comes from the kb's facts: the product (mate/6,
component_contacts/2), part_tool/2, part_feeder/2, and the state's fluents,
read by the roles planning.kb's estimate_fluent/2 gives them (which fluent
says that an object is held, on the table, in a pallet...).
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass, field
from typing import Any

from recall.kb.planning.task import GroundTask, ones
from recall.lang import Engine, writeq
from recall.lang.terms import Atom, Struct, Var, deref, resolve, to_list

NONE = Atom("none")
_NO_MASKS = (0, 0, 0, ())
ANY = None          # a goal that does not care (the pallet of the nominal goal)

ROLES = frozenset({"assembled", "rep", "type", "defective", "pallet", "feeder", "robot", "table", "tool",
                   "no_tool", "pallet_now", "fixture_with", "fixture_free"})
_ROLE_TABLES: weakref.WeakKeyDictionary[Engine, dict[tuple[str, int], str]] = weakref.WeakKeyDictionary()


def fluent_roles(engine: Engine) -> dict[tuple[str, int], str]:
    """(fluent name, arity) -> the role the estimates read it in, from the
    kb's estimate_fluent/2 (planning.kb): which fluent says what is domain
    knowledge; what each role counts for is this module's. Read once per
    engine, as the product is: the kb is consulted before any estimate."""
    hit = _ROLE_TABLES.get(engine)
    if hit is None:
        hit = {}
        if ("estimate_fluent", 2) in engine.preds:
            ind, role = Var(), Var()
            for _ in engine.run(Struct("estimate_fluent", (ind, role))):
                i, r = resolve(ind), resolve(role)
                if (type(i) is Struct and i.name == "/" and len(i.args) == 2 and type(i.args[0]) is Atom
                        and type(i.args[1]) is int and type(r) is Atom and r.name in ROLES):
                    hit.setdefault((i.args[0].name, i.args[1]), r.name)
        _ROLE_TABLES[engine] = hit
    return hit


def fluent_for(engine: Engine, role: str) -> str:
    """The name of the fluent that plays `role` in the kb's estimate_fluent/2
    (planning.kb): Python asks for "the object-type fluent" and the kb says
    that it is object_type/2."""
    for (name, _arity), r in fluent_roles(engine).items():
        if r == role:
            return name
    raise LookupError(f"the kb declares no fluent for the role {role!r} (estimate_fluent/2 in planning.kb)")


@dataclass
class Target:
    """What the estimate drives toward: components assembled (with sound
    objects) in a fixture, the tool and pallet at the end, and whether the
    robot ends holding an object."""
    product: Any
    fixture: Any
    components: frozenset
    tool: Any = NONE            # the gripper attached at the end, NONE for none
    pallet: Any = ANY           # the pallet in the system at the end, NONE, or ANY
    holding: bool = False
    on_table: tuple = ()        # (part type, n): n sound objects of it left on the table at the end
    in_feeders: tuple = ()      # (feeder, part type): the feeders that hold a part at the end

    @classmethod
    def from_facts(cls, facts: list[Any], exact: bool, roles: dict[tuple[str, int], str]) -> Target | None:
        """The target of a goal list (exact=False: a nominal goal) or of an
        expected state (exact=True: tool and pallet as it has them)."""
        prod = fix = None
        comps = set()
        tool: Any = NONE if exact else ANY
        pallet: Any = NONE if exact else ANY
        holding = False
        table, types, defective, fed = [], {}, set(), []
        for f in facts:
            if type(f) is not Struct:
                continue
            role, a = roles.get((f.name, len(f.args))), f.args
            if role == "table":
                table.append(a[0])
            elif role == "feeder":
                fed.append((a[1], a[0]))
            elif role == "type":
                types[a[0]] = a[1]
            elif role == "defective":
                defective.add(a[0])
            elif role == "fixture_with":
                fix, prod = a
            elif role == "assembled":
                comps.add(a[0])
                prod, fix = a[1], a[2]
            elif role == "tool":
                tool = a[1]
            elif role == "pallet_now":
                pallet = a[0]
            elif role == "robot":
                holding = True
            elif role == "no_tool":
                tool = NONE
        if prod is None:
            return None
        counts: dict[Any, int] = {}
        for o in table:
            if o not in defective and o in types:
                counts[types[o]] = counts.get(types[o], 0) + 1
        on_table = tuple(sorted(counts.items(), key=lambda kv: writeq(kv[0]))) if exact else ()
        in_feeders = tuple(sorted(((fd, types[o]) for fd, o in fed if o in types), key=lambda x: writeq(x[0]))) \
            if exact else ()
        return cls(prod, fix, frozenset(comps), tool, pallet, holding, on_table, in_feeders)


@dataclass
class _Product:
    components: list[Any]                     # in mate/6 order
    part: dict[Any, Any]
    prev: dict[Any, tuple]
    ancestors: dict[Any, frozenset]            # transitive prev
    contacts: dict[Any, frozenset] = field(default_factory=dict)


class AssemblyEstimate:
    """The estimate for one ground task and one target."""

    def __init__(self, engine: Engine, task: GroundTask, target: Target) -> None:
        self.task = task
        self.target = target
        self.product = _product(engine, target.product)
        self.tool_of: dict[Any, Any] = _pairs(engine, "part_tool")
        self.feeder_parts = set(_pairs(engine, "part_feeder"))
        self.roles: list[tuple[str, tuple] | None] = []
        roles = fluent_roles(engine)
        for f in task.facts:
            key = (f.name, len(f.args)) if type(f) is Struct else None
            role = roles.get(key)
            self.roles.append((role, f.args) if role else None)
        self._memo: dict[Any, float] = {}
        self._item_cache: dict[Any, Any] = {}
        self._tasks()
        self._masks()
        self.reason: str | None = None          # why the last call found a dead end
        self.removals = self.assemblies = 0     # the last call's |R| and |M|

    # -- reading a state --------------------------------------------------------
    def _read(self, bits: int) -> dict[str, Any]:
        s: dict[str, Any] = {"assembled": set(), "rep": {}, "type": {}, "defective": set(), "where": {},
                             "tool": NONE, "pallet_now": NONE, "fixture_with": None, "fixture_free": False,
                             "held": None}
        roles = self.roles
        prod, fix = self.target.product, self.target.fixture
        for i in ones(bits):
            r = roles[i]
            if r is None:
                continue
            role, a = r
            if role == "assembled":
                if a[1] is prod and a[2] is fix:
                    s["assembled"].add(a[0])
            elif role == "rep":
                s["rep"][a[0]] = a[1]
            elif role == "type":
                s["type"][a[0]] = a[1]
            elif role == "defective":
                s["defective"].add(a[0])
            elif role == "pallet":
                s["where"][a[0]] = ("pallet", a[1])
            elif role == "feeder":
                s["where"][a[0]] = ("feeder", a[1])
            elif role == "robot":
                s["where"][a[0]] = ("robot", a[1])
                s["held"] = a[0]
            elif role == "table":
                s["where"][a[0]] = ("table", None)
            elif role == "tool":
                s["tool"] = a[1]
            elif role == "pallet_now":
                s["pallet_now"] = a[0]
            elif role == "fixture_with":
                if a[0] is fix:
                    s["fixture_with"] = a[1]
            elif role == "fixture_free":
                if a[0] is fix:
                    s["fixture_free"] = True
        return s

    # -- the estimate -------------------------------------------------------------
    # A state is read in three parts, each a mask of its facts: the product
    # (assembled components, what represents them, the fixture, defects),
    # the stock (where each object is, its type) and the configuration (tool
    # and pallet). The work is memoized per part: what must come off and go
    # on per product part, the handling and feeds per product and stock, the
    # total per whole; a search step changes one part at a time, so most
    # calls are dictionary look-ups.
    def _masks(self) -> None:
        core = stock = conf = 0
        for i, r in enumerate(self.roles):
            if r is None:
                continue
            role = r[0]
            if role in ("assembled", "rep", "fixture_with", "fixture_free", "defective"):
                core |= 1 << i
            if role in ("type", "pallet", "feeder", "robot", "table", "defective"):
                stock |= 1 << i
            if role in ("tool", "pallet_now"):
                conf |= 1 << i
        self._core_mask, self._stock_mask, self._conf_mask = core, stock, conf
        self._stock_index()
        self._whole: dict[tuple[int, int, int], tuple] = {}
        self._by_core: dict[int, Any] = {}
        self._by_stock: dict[tuple[int, int], Any] = {}
        self._tool_costs: dict[tuple, float] = {}
        self._configs: dict[int, tuple[Any, Any]] = {}     # conf -> (tool, pallet in the system)
        self._resources: dict[tuple, float] = {}

    def __call__(self, bits: int) -> float | None:
        key = (bits & self._core_mask, bits & self._stock_mask, bits & self._conf_mask)
        hit = self._whole.get(key)
        if hit is None:
            hit = self._whole[key] = self._estimate(*key)
        value, self.reason, self.removals, self.assemblies = hit
        return value

    def parts(self, bits: int) -> tuple:
        """(the product part, the stock part, (value, reason, |R|, |M|)) as the
        memoized estimate reads the state."""
        core, stock = bits & self._core_mask, bits & self._stock_mask
        value = self(bits)
        return (self._product_part(core), self._stock_part(core, stock),
                (value, self.reason, self.removals, self.assemblies))

    def from_scratch(self, bits: int) -> tuple:
        """parts() with no memo and every part given the whole state (the
        memoized estimate must equal it: a fact a part's mask left out would show)."""
        names = ("_whole", "_by_core", "_by_stock", "_tool_costs", "_memo", "_item_cache", "_configs",
                 "_resources")
        saved = [getattr(self, n) for n in names]
        for n in names:
            setattr(self, n, {})
        try:
            return self._product_part(bits), self._stock_part(bits, bits), self._estimate(bits, bits, bits)
        finally:
            for n, v in zip(names, saved):
                setattr(self, n, v)

    def _product_part(self, core: int) -> Any:
        """What must come off and go on: a tuple, or a dead end's reason (a str)."""
        hit = self._by_core.get(core)
        if hit is not None:
            return hit
        t = self.target
        p = self.product
        s = self._read(core)
        if s["fixture_with"] is t.product:
            fixture = 0
        elif s["fixture_with"] is not None:
            hit = self._by_core[core] = f"the fixture {writeq(t.fixture)} holds another product"
            return hit
        elif s["fixture_free"]:
            fixture = 1
        else:
            hit = self._by_core[core] = f"the fixture {writeq(t.fixture)} is not available"
            return hit
        assembled = s["assembled"]
        rep, defective = s["rep"], s["defective"]
        # what must come off, and what must go on
        remove = {c for c in assembled if rep.get(c) in defective or c not in t.components}
        if remove:
            for c in assembled:
                if c not in remove and p.ancestors.get(c, frozenset()) & remove:
                    remove.add(c)
        missing = {c for c in t.components if c not in assembled or c in remove}
        # objects: usable (not defective, not held by a component that stays)
        kept_objects = {rep.get(c) for c in assembled if c not in remove}
        need: dict[Any, int] = {}
        for c in missing:
            need[p.part[c]] = need.get(p.part[c], 0) + 1
        freed = []
        for c in remove:
            o = rep.get(c)
            if o is not None and o not in defective and o not in kept_objects:
                freed.append(p.part[c])
        blocked = {c for c in missing if p.ancestors.get(c, frozenset()) & remove}
        defective_contact = {c for c in missing
                             if any(x in assembled and rep.get(x) in defective for x in p.contacts.get(c, ()))}
        # A sound object taken off c is released unless it can go straight
        # into another missing component x of its part type. When c comes
        # off, everything above c is off and everything of R below c is still
        # on; so x cannot take it if x needs c, if x stands on a component of
        # R below c (x would have to come off again, an assembly more), or if
        # x touches a defective component below c. One component takes one
        # object (two into one cost it an assembly more): past the number of
        # such components, the objects are released too.
        forced = 0
        straight: dict[Any, int] = {}
        takers: dict[Any, set] = {}
        for c in remove:
            o = rep.get(c)
            part = p.part[c]
            if o in defective:
                forced += 1
                continue
            below = p.ancestors.get(c, frozenset())
            fits = {x for x in missing if p.part[x] is part and x != c
                    and c not in p.ancestors.get(x, ()) and not p.ancestors.get(x, frozenset()) & remove & below
                    and not any(d in below and d in assembled and rep.get(d) in defective
                                for d in p.contacts.get(x, ()))}
            if fits:
                straight[part] = straight.get(part, 0) + 1
                takers.setdefault(part, set()).update(fits)
            else:
                forced += 1
        for part, n in straight.items():
            forced += max(0, n - len(takers[part]))
        # parts of which an object held at the start is usable for the assembly
        usable_parts = {p.part[x] for x in missing if x not in blocked and x not in defective_contact}
        rem = 0
        bit = self._bit
        for c in remove:
            rem |= 1 << bit[("off", c)]
        for c in missing:
            rem |= 1 << bit[("on", c)]
        bad = frozenset(x for x in assembled if rep.get(x) in defective)
        hit = self._by_core[core] = (fixture, frozenset(remove), frozenset(missing), need, freed, forced,
                                     frozenset(usable_parts), rem, bad)
        return hit

    def _stock_index(self) -> None:
        """Masks that count the stock by part type: an object whose type is
        fixed (one object_type/2 fact, in the initial state, never deleted)
        counts through masks of its place facts; the others (new objects,
        whose type depends on the feeder) are read fact by fact."""
        task = self.task
        types: dict[Any, list[int]] = {}
        places: dict[Any, list[tuple[int, str, Any]]] = {}
        self._robot: dict[int, Any] = {}
        self._defective_bits: dict[int, Any] = {}
        deleted = 0
        for op in task.ops:
            deleted |= op.delete
        for i, r in enumerate(self.roles):
            if r is None:
                continue
            role, a = r
            if role == "type":
                types.setdefault(a[0], []).append(i)
            elif role in ("pallet", "feeder", "robot", "table"):
                places.setdefault(a[0], []).append((i, role, a[1] if role == "pallet" else None))
                if role == "robot":
                    self._robot[i] = a[0]
        fixed: dict[Any, Any] = {}
        for o, ids in types.items():
            if len(ids) == 1 and task.init >> ids[0] & 1 and not deleted >> ids[0] & 1:
                fixed[o] = self.roles[ids[0]][1][1]
        self._fixed_type = fixed
        self._dynamic = [(o, [(1 << i, self.roles[i][1][1]) for i in types.get(o, [])],
                          [(1 << i, role, pal) for i, role, pal in ps])
                         for o, ps in places.items() if o not in fixed]
        where_of: dict[Any, int] = {}
        outside_of: dict[Any, int] = {}
        table_of: dict[Any, int] = {}
        pallet_of: dict[Any, dict[Any, int]] = {}
        self._object_mask: dict[Any, int] = {}
        for o, ps in places.items():
            m = 0
            for i, _, _ in ps:
                m |= 1 << i
            self._object_mask[o] = m
            if o not in fixed:
                continue
            part = fixed[o]
            for i, role, pal in ps:
                where_of[part] = where_of.get(part, 0) | 1 << i
                if role == "pallet":
                    d = pallet_of.setdefault(part, {})
                    d[pal] = d.get(pal, 0) | 1 << i
                else:
                    outside_of[part] = outside_of.get(part, 0) | 1 << i
                if role == "table":
                    table_of[part] = table_of.get(part, 0) | 1 << i
        # per part type: the place facts of its objects of a fixed type (all,
        # outside a pallet, on the table) and per pallet
        self._part_masks = {part: (where_of[part], outside_of.get(part, 0), table_of.get(part, 0),
                                   tuple(pallet_of.get(part, {}).items())) for part in where_of}
        self._table_wanted = dict(self.target.on_table)
        in_feeder: dict[Any, int] = {}
        for i, r in enumerate(self.roles):
            if r is not None and r[0] == "feeder":
                in_feeder[r[1][1]] = in_feeder.get(r[1][1], 0) | 1 << i
        self._in_feeder = in_feeder
        self._robot_mask = sum(1 << i for i in self._robot)
        dmask = 0
        for i, r in enumerate(self.roles):
            if r is not None and r[0] == "defective":
                dmask |= 1 << i
        self._defective_mask = dmask

    def _defective_in(self, stock: int) -> tuple[frozenset, int]:
        """The defective objects of the stock, and the mask of their place facts."""
        d = stock & self._defective_mask
        hit = self._defective_bits.get(d)
        if hit is None:
            objs = frozenset(self.roles[i][1][0] for i in ones(d))
            m = 0
            for o in objs:
                m |= self._object_mask.get(o, 0)
            hit = self._defective_bits[d] = (objs, m)
        return hit

    def _stock_part(self, core: int, stock: int) -> Any:
        """Handling, feeds and the pallets the stock needs: a tuple, or a dead end's reason."""
        key = (core, stock)
        hit = self._by_stock.get(key)
        if hit is not None:
            return hit
        prod = self._product_part(core)
        if type(prod) is str:
            hit = self._by_stock[key] = prod
            return hit
        fixture, remove, missing, need, freed, forced, usable_parts, rem, bad = prod
        t = self.target
        p = self.product
        defective, dplaces = self._defective_in(stock)
        sound = stock & ~dplaces
        avail: dict[Any, int] = {}
        outside: dict[Any, int] = {}
        on_table: dict[Any, int] = {}
        pallets_of: dict[Any, set] = {}
        table_wanted = self._table_wanted
        # a feeder the target has loaded holds one more sound object at the
        # end -- unless it holds a defective one now, which may stay there
        loaded: dict[Any, int] = {}
        for feeder, part in t.in_feeders:
            there = stock & self._in_feeder.get(feeder, 0)
            if not there & dplaces:
                loaded[part] = loaded.get(part, 0) + 1
        wanted = need.keys() | table_wanted.keys() | loaded.keys()
        masks = self._part_masks
        for part in wanted:
            where, out, table, pallets = masks.get(part, _NO_MASKS)
            avail[part] = (sound & where).bit_count()
            outside[part] = (sound & out).bit_count()
            on_table[part] = (sound & table).bit_count()
            pallets_of[part] = {pal for pal, m in pallets if sound & m} if sound & where & ~out else set()
        for o, tbits, pbits in self._dynamic:
            if o in defective or not stock & self._object_mask[o]:
                continue
            part = None
            for tb, tp in tbits:
                if stock & tb:
                    part = tp
            if part not in wanted:
                continue
            for pb, role, pal in pbits:
                if stock & pb:
                    avail[part] += 1
                    if role == "pallet":
                        pallets_of[part].add(pal)
                    else:
                        outside[part] += 1
                        if role == "table":
                            on_table[part] += 1
                    break
        for part in freed:
            avail[part] = avail.get(part, 0) + 1
            outside[part] = outside.get(part, 0) + 1
        # every object the target leaves on the table is a sound one of its
        # part type that no component uses, put down there by a release
        feeds = table_short = 0
        dead = []
        for part in wanted:
            n = need.get(part, 0) + table_wanted.get(part, 0) + loaded.get(part, 0)
            table_short += max(0, table_wanted.get(part, 0) - on_table[part])
            short = n - avail.get(part, 0)
            if short > 0:
                if part in self.feeder_parts:
                    feeds += short
                else:
                    dead.append(part)
        if dead:
            # the reason names the first part short, in the standard order of terms
            part = min(dead, key=writeq)
            s = self._read(stock)
            users = [writeq(c) for c in sorted(missing, key=writeq) if p.part[c] is part]
            if table_wanted.get(part):
                users.append(f"{table_wanted[part]} left on the table")
            hit = self._by_stock[key] = (
                f"no usable {writeq(part)} for {', '.join(users)}: "
                f"{_stock_text(part, s['type'], s['defective'], s['where'])} and no feeder supplies one")
            return hit
        # handling: loads and unloads of the robot
        held = None
        x = stock & self._robot_mask
        if x:
            held = self._robot[ones(x)[-1]]
        hs = 1 if held is not None else 0
        if held is not None:
            part = self._type_in(held, stock)
            usable = held not in defective and part in usable_parts
            if held in defective or not need.get(part) or (remove and not usable):
                forced += 1
        he = 1 if t.holding else 0
        m, r = len(missing), len(remove)
        handling = max(2 * m + 2 * max(forced, table_short) + he - hs,
                       2 * r + hs - he if r >= m - hs else 2 * m - hs - he)
        # a part type with no feeder and fewer usable objects outside the
        # pallets than it needs takes one from a pallet: when one pallet
        # holds them all, that pallet comes into the system; when none is
        # outside, every assembly of it waits for that pallet (pallet_map)
        needs = set()
        pallet_map = {}
        for part in need:
            if part in self.feeder_parts:
                continue
            pals = pallets_of.get(part, set())
            out = outside.get(part, 0)
            if len(pals) == 1 and out < need[part] + table_wanted.get(part, 0):
                (pal,) = pals
                needs.add(pal)
                if out == 0:
                    pallet_map[part] = pal
        direct = not remove and forced == 0 and table_short == 0
        if direct:
            handling = max(handling, 2 * m - hs - he)
        hit = self._by_stock[key] = (fixture + handling + feeds, frozenset(needs), pallet_map, direct,
                                     tuple(sorted(pallet_map.items(), key=lambda kv: kv[0].name)))
        return hit

    def _type_in(self, o: Any, stock: int) -> Any:
        part = self._fixed_type.get(o)
        if part is not None:
            return part
        for obj, tbits, _ in self._dynamic:
            if obj is o:
                for tb, tp in tbits:
                    if stock & tb:
                        part = tp
        return part

    def _estimate(self, core: int, stock: int, conf: int) -> tuple:
        """(value or None, reason, |R|, |M|) of the state with these parts."""
        prod = self._product_part(core)
        if type(prod) is str:
            return None, prod, 0, 0
        _, remove, missing, _, _, _, _, rem, bad = prod
        part = self._stock_part(core, stock)
        if type(part) is str:
            return None, part, 0, 0
        base, needs, pallet_map, direct_ok, _ = part
        config = self._configs.get(conf)
        if config is None:
            s = self._read(conf)
            config = self._configs[conf] = (s["tool"], s["pallet_now"])
        t0, p0 = config
        # the configuration changes: the same tasks, defects, configuration
        # and pallet needs cost the same
        rkey = (rem, bad, t0, p0, needs, part[4], direct_ok)
        resource = self._resources.get(rkey)
        if resource is None:
            key = (rem, bad, t0)
            tool_cost = self._tool_costs.get(key)
            if tool_cost is None:
                tool_cost = self._tool_costs[key] = self._config_cost(rem, bad, t0, None, None, None)
            pallet_cost = _pallet_cost(needs, p0, self.target.pallet)
            resource = tool_cost + pallet_cost
            if direct_ok:
                direct = self._config_cost(rem, bad, t0, p0, pallet_map, part[4])
                resource = min(direct, tool_cost + pallet_cost + 2)
            self._resources[rkey] = resource
        return base + resource, None, len(remove), len(missing)

    # -- the configuration search (dp/7 of planning.kb) ------------------------------------
    # Tasks are "off" (remove) and "on" (assemble) per component, one bit each;
    # a task waits for the ones before it: a removal for the removals above
    # it, an assembly for the assemblies it needs, its own removal, and the
    # removal of a defective contact. The memo is kept across states: the
    # same remaining tasks and configuration cost the same.
    def _tasks(self) -> None:
        p = self.product
        self._bit = {}
        names = [("off", c) for c in p.components] + [("on", c) for c in p.components]
        for i, name in enumerate(names):
            self._bit[name] = i
        self._names = names
        self._tool = [self.tool_of.get(p.part[c]) for _, c in names]
        pre = []
        for kind, c in names:
            m = 0
            if kind == "off":
                for d in p.components:
                    if d != c and c in p.ancestors.get(d, ()):
                        m |= 1 << self._bit[("off", d)]
            else:
                for a in p.prev.get(c, ()):
                    if ("on", a) in self._bit:
                        m |= 1 << self._bit[("on", a)]
                m |= 1 << self._bit[("off", c)]
            pre.append(m)
        self._pre = pre

    def _items(self, bad: frozenset, pallet_map: dict | None, pallet_key: tuple | None) -> list:
        """The tasks as (tool, pallet, tasks before it); `pallet_key` is the
        pallet map as sorted pairs (the stock part carries it), None without one."""
        key = (bad, pallet_key)
        hit = self._item_cache.get(key)
        if hit is not None:
            return hit
        p = self.product
        items = []
        for i, (kind, c) in enumerate(self._names):
            m = self._pre[i]
            if kind == "on":
                for x in p.contacts.get(c, ()):
                    if x in bad:
                        m |= 1 << self._bit[("off", x)]
            pallet = pallet_map.get(p.part[c], NONE) if pallet_map is not None and kind == "on" else NONE
            items.append((self._tool[i], pallet, m))
        hit = self._item_cache[key] = (items, key)
        return hit

    def _config_cost(self, rem: int, bad: frozenset, t0: Any, p0: Any, pallet_map: dict | None,
                     pallet_key: tuple | None) -> float:
        """Least cost of tool (and, with a pallet map, pallet) changes that do
        the tasks in `rem` in an order the precedences allow, ending as the
        target wants."""
        items, key = self._items(bad, pallet_map, pallet_key)
        direct = pallet_map is not None
        end_pallet = self.target.pallet if direct else ANY
        return self._dp(key, items, rem, t0, p0 if direct else NONE, self.target.tool, end_pallet)

    def _dp(self, key: Any, items: list, rem: int, tool: Any, pallet: Any, end_tool: Any, end_pallet: Any) -> float:
        rem = _close(items, rem, tool, pallet)
        if not rem:
            return _change(tool, end_tool) + (0 if end_pallet is ANY else _change(pallet, end_pallet))
        memo_key = (key, rem, tool, pallet)
        hit = self._memo.get(memo_key)
        if hit is not None:
            return hit
        moves = set()
        for i in ones(rem):
            t, pal, pre = items[i]
            if pre & rem == 0:
                moves.add((t, pallet if pal is NONE else pal))
        best = float("inf")
        for t, pal in moves:
            step = _change(tool, t) + _change(pallet, pal)
            if step >= best:
                continue
            best = min(best, step + self._dp(key, items, rem, t, pal, end_tool, end_pallet))
        self._memo[memo_key] = best
        return best

def _close(items: list, rem: int, tool: Any, pallet: Any) -> int:
    """Do every ready task that fits the configuration, to a fixpoint (free)."""
    while True:
        before = rem
        for i in ones(rem):
            t, pal, pre = items[i]
            if t is tool and pre & rem == 0 and (pal is NONE or pal is pallet):
                rem &= ~(1 << i)
        if rem == before:
            return rem


def _change(a: Any, b: Any) -> int:
    if a is b or b is ANY:
        return 0
    if a is NONE or b is NONE:
        return 1
    return 2


def _pallet_cost(needs: set, p0: Any, pg: Any) -> int:
    """Feeds and putaways: every needed pallet brought in, one at a time, and the
    system left as the target wants."""
    feeds = len(needs - {p0})
    if pg is not ANY and pg is not NONE:
        if pg not in needs and pg is not p0:
            feeds += 1
        elif pg is p0 and needs - {p0}:
            feeds += 1
    present_at_end = (pg is not NONE) if pg is not ANY else (feeds > 0 or p0 is not NONE)
    puts = feeds + (1 if p0 is not NONE else 0) - (1 if present_at_end else 0)
    return feeds + max(0, puts)


def _stock_text(part: Any, types: dict, defective: set, where: dict) -> str:
    objs = sorted((o for o, t in types.items() if t is part), key=writeq)
    if not objs:
        return f"there is no {writeq(part)} in the cell"
    names = ", ".join(writeq(o) for o in objs)
    if any(o in defective for o in objs):
        return f"the {writeq(part)} objects in the cell ({names}) are defective or in use"
    return f"every {writeq(part)} in the cell ({names}) is in use"


_PRODUCTS: weakref.WeakKeyDictionary[Engine, dict[Any, _Product]] = weakref.WeakKeyDictionary()


def _product(engine: Engine, prod: Any) -> _Product:
    known = _PRODUCTS.setdefault(engine, {})
    hit = known.get(prod)
    if hit is not None:
        return hit
    comps: list[Any] = []
    part: dict[Any, Any] = {}
    prev: dict[Any, tuple] = {}
    if ("mate", 6) in engine.preds:
        c, pt, pv = Var(), Var(), Var()
        for _ in engine.run(Struct("mate", (prod, c, pt, Var(), pv, Var()))):
            name = deref(c)
            comps.append(name)
            part[name] = resolve(pt)
            prev[name] = tuple(to_list(resolve(pv)) or ())
    ancestors: dict[Any, frozenset] = {}

    def anc(x: Any, seen: tuple = ()) -> frozenset:
        if x in ancestors:
            return ancestors[x]
        out: set = set()
        for a in prev.get(x, ()):
            if a in seen:
                continue
            out.add(a)
            out |= anc(a, seen + (x,))
        ancestors[x] = frozenset(out)
        return ancestors[x]

    for x in comps:
        anc(x)
    contacts = {}
    if ("component_contacts", 2) in engine.preds:
        c, lst = Var(), Var()
        for _ in engine.run(Struct("component_contacts", (c, lst))):
            name = deref(c)
            if name in part:
                contacts[name] = frozenset(to_list(resolve(lst)) or ())
    hit = known[prod] = _Product(comps, part, prev, ancestors, contacts)
    return hit


def _pairs(engine: Engine, name: str) -> dict[Any, Any]:
    out: dict[Any, Any] = {}
    if (name, 2) not in engine.preds:
        return out
    a, b = Var(), Var()
    for _ in engine.run(Struct(name, (a, b))):
        out.setdefault(resolve(a), resolve(b))
    return out
