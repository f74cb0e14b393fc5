"""What leaves the cell: presence sensors, the fixture's mate sensors and the
rendering snapshot. Reads only; no ground truth (faults, flaws) passes here.

The presence record's paths are what kb/monitoring.kb's sensor_path/2 names
(e.g. feeder_slot(F) -> feeders/F/slot); see `sim.protocol` for the contract.
"""
from __future__ import annotations

import math
from typing import Any

from .bodies import Target
from .layout import PartType, Pose
from .targets import Targets
from .world import World


class Sensors:
    """The sensors of one world."""

    def __init__(self, world: World, targets: Targets):
        self.w = world
        self.targets = targets

    def presence(self) -> dict[str, Any]:
        """Presence sensors: what a supervisor can see without ground truth."""
        w, tg = self.w, self.targets
        L = w.layout
        where = tg.positions()
        feeders = {}
        for f, spec in L.feeders.items():
            feeders[f] = {"slot": tg.occupant(spec.pose, where=where) is not None,
                          "chute": any(o.in_chute == f for o in w.objects.values())}
        tool_places = {}
        for tp, pose in L.tool_places.items():
            tool_places[tp] = any(t is not w.tool and
                                  math.hypot(t.body.position.x - pose.x, t.body.position.y - pose.y) < 0.005
                                  for t in w.tools.values())
        systems = {ps: next((p.name for p in w.pallets.values() if p.at == ps), None)
                   for ps in L.pallet_systems}
        stock: dict[str, bool] = {}
        for p in w.pallets.values():
            if p.at is None:
                continue
            pp = Pose(p.body.position.x, p.body.position.y, p.body.angle)
            for s in L.pallets[p.name].slots:
                stock[s.name] = tg.occupant(pp.compose(s.rel), where=where) is not None
        return {"gripper_holding": w.held is not None,
                "tool": w.tool.name if w.tool else None,
                "level": w.level,
                "quill_z": round(w.z, 4),
                "in_position": w.in_position,
                "tool_places": tool_places,
                "feeders": feeders,
                "pallet_systems": systems,
                "pallet_slots": stock,
                "fixtures": dict(w.fixture_product),
                "mates": self.mates_occupied()}

    def mates_occupied(self) -> dict[str, bool]:
        """Each component of the product in a fixture: is a part home in its mate?"""
        w = self.w
        out: dict[str, bool] = {}
        for fix, prod in w.fixture_product.items():
            if prod is None:
                continue
            fpose = w.layout.fixtures[fix].pose
            for comp, m in w.layout.products[prod].items():
                tgt = Target("mate", (prod, comp), fpose.compose(m.rel), m, fpose, prod)
                out[comp] = self.targets.seated_at(tgt, m, include_held=True) is not None
        return out

    def assembled(self) -> list[str]:
        """The components whose mate sensors report a part in place."""
        return [c for c, ok in self.mates_occupied().items() if ok]

    def snapshot(self) -> dict[str, Any]:
        """Plain-data picture of the cell, for rendering."""
        w = self.w
        L = w.layout

        def shape_desc(name: str, part: PartType, pose: Pose, z: float, **extra: Any) -> dict[str, Any]:
            return {"name": name, "part": part.name, "kind": part.shape.kind, "dims": part.shape.dims,
                    "x": pose.x, "y": pose.y, "th": pose.th, "z": z, "h": part.shape.height,
                    "colour": part.colour, **extra}

        fixtures = []
        for f, spec in L.fixtures.items():
            prod = w.fixture_product[f]
            mates = []
            if prod:
                for comp, m in L.products[prod].items():
                    p = spec.pose.compose(m.rel)
                    mates.append({"comp": comp, "x": p.x, "y": p.y, "th": p.th, "part": m.part,
                                  "kind": L.parts[m.part].shape.kind, "dims": L.parts[m.part].shape.dims,
                                  "colour": L.parts[m.part].colour})
            fixtures.append({"name": f, "x": spec.pose.x, "y": spec.pose.y, "th": spec.pose.th,
                             "size": spec.size, "product": prod, "mates": mates})
        return {
            "t": w.t, "label": w.task_label, "index": w.task_index,
            "table": L.table,
            "arm": {"base": L.arm.base, "elbow": w.kin.elbow_point(w.q), "tip": tuple(w.tip_pose),
                    "z": w.z, "level": w.level, "z_up": L.arm.z_up},
            "tool_places": [{"name": n, "x": p.x, "y": p.y, "th": p.th} for n, p in L.tool_places.items()],
            "tools": [{"name": t.name, "x": t.body.position.x, "y": t.body.position.y, "th": t.body.angle,
                       "size": t.size, "mounted": t is w.tool} for t in w.tools.values()],
            "feeders": [{"name": n, "x": s.pose.x, "y": s.pose.y, "th": s.pose.th} for n, s in L.feeders.items()],
            "pallets": [{"name": p.name, "x": p.body.position.x, "y": p.body.position.y, "th": p.body.angle,
                         "size": p.size} for p in w.pallets.values()],
            "pallet_systems": [{"name": n, "x": p.x, "y": p.y, "th": p.th} for n, p in L.pallet_systems.items()],
            "fixtures": fixtures,
            "parts": sorted((shape_desc(o.name, o.part, o.pose, o.z, held=o is w.held)
                             for o in w.objects.values()), key=lambda d: d["z"]),
            "obstacles": [{"x": ob.body.position.x, "y": ob.body.position.y, "th": ob.body.angle,
                           "size": ob.size, "h": ob.height} for ob in w.obstacles],
        }
