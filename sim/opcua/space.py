"""The address space of a served cell: its nodes, built once, and the
variables brought up to date after each operation.

Namespace `urn:recall:cell`; every node has a string node id spelled as its
path (`ns=<idx>;s=Cell.PackMLState`, `s=Cell.Presence.mates.sp1`), so a
third-party client can address it without browsing. Variables are written
only when their value changed: most presence sensors do not change from one
elementary operation to the next, and the supervisor calls hundreds of them
per product, so the presence dict is first compared whole (one C-level
comparison) and only on a difference walked leaf by leaf.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from asyncua import Server, ua

NAMESPACE = "urn:recall:cell"


def node_id(idx: int, path: str) -> ua.NodeId:
    return ua.NodeId(path, idx)


def argument(name: str, vtype: ua.VariantType, description: str, array: bool = False) -> ua.Argument:
    a = ua.Argument()
    a.Name = name
    a.DataType = ua.NodeId(vtype.value)
    a.ValueRank = 1 if array else -1
    a.ArrayDimensions = [0] if array else []
    a.Description = ua.LocalizedText(description)
    return a


def _leaf(value: Any) -> ua.Variant:
    """A presence sensor's value as a variant (None: an empty string)."""
    if isinstance(value, bool):
        return ua.Variant(value, ua.VariantType.Boolean)
    if isinstance(value, (int, float)):
        return ua.Variant(float(value), ua.VariantType.Double)
    return ua.Variant("" if value is None else str(value), ua.VariantType.String)


@dataclass
class Variables:
    """The Cell's variables and the values last written to them."""

    server: Server
    idx: int
    ids: dict[str, ua.NodeId] = field(default_factory=dict)
    last: dict[str, Any] = field(default_factory=dict)
    presence: dict[str, Any] | None = None          # the presence dict last written
    leaves: list[tuple[str, tuple[str, ...]]] = field(default_factory=list)   # (path, keys) of each sensor
    raw: dict[str, Any] = field(default_factory=dict)   # each sensor's value last written, as the cell gave it

    async def add(self, parent: Any, path: str, name: str, value: ua.Variant) -> None:
        nid = node_id(self.idx, path)
        await parent.add_variable(nid, ua.QualifiedName(name, self.idx), value)
        self.ids[path] = nid
        self.last[path] = value.Value

    async def set(self, path: str, value: ua.Variant) -> None:
        if self.last.get(path) == value.Value:
            return
        self.last[path] = value.Value
        await self.server.write_attribute_value(self.ids[path], ua.DataValue(value))

    async def add_presence(self, parent: Any, path: str, presence: dict[str, Any],
                           keys: tuple[str, ...] = ()) -> None:
        """One variable per sensor, a folder per group (mates, feeders, ...), named as the kb names them."""
        if not keys:
            self.presence = presence
        for key, value in presence.items():
            sub = f"{path}.{key}"
            if isinstance(value, dict):
                folder = await parent.add_folder(node_id(self.idx, sub), ua.QualifiedName(str(key), self.idx))
                await self.add_presence(folder, sub, value, (*keys, key))
            else:
                await self.add(parent, sub, str(key), _leaf(value))
                self.leaves.append((sub, (*keys, key)))
                self.raw[sub] = value

    async def set_presence(self, presence: dict[str, Any]) -> None:
        """Write the sensors that changed (a sensor that was not there at
        the start is not served; one gone keeps its last value)."""
        if presence == self.presence:
            return
        self.presence = presence
        for path, keys in self.leaves:
            value: Any = presence
            for k in keys:
                if not isinstance(value, dict) or k not in value:
                    break
                value = value[k]
            else:
                if isinstance(value, dict):       # a sensor that became a group: not served
                    continue
                if type(value) is not type(self.raw[path]) or value != self.raw[path]:
                    self.raw[path] = value
                    await self.set(path, _leaf(value))
