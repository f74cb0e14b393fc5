"""The cell as an OPC UA endpoint (sim/opcua): the adapter passes check_cell,
its readings are the in-process cell's bit for bit, the PackML state machine
follows the cell's failures, subscriptions deliver, and every way the link
or the server can go wrong is CellUnavailable (before a run) or CellLost
(during one) with a message -- never a wrong reading."""
from __future__ import annotations

import asyncio
import time

import pytest

pytest.importorskip("asyncua")

from asyncua import Client, Server, ua
from opcua_support import Served, free_port, served

from recall.sim.cell import Cell
from recall.sim.conformance import CHECKS, check_cell
from recall.sim.opcua.client import OpcUaCell
from recall.sim.opcua.errors import CellLost, CellUnavailable
from recall.sim.opcua.link import LoopThread
from recall.sim.opcua.server import CellServer
from recall.sim.opcua.space import NAMESPACE
from recall.sim.protocol import UnknownOperation

FAULTS = ["slip:op=10", "defective:peg_o3@self"]


@pytest.fixture
def cells(layout):
    """Connect to served cells; everything started is stopped."""
    opened: list = []

    def connect(faults=(), seed=0, timeout=5.0, server=None):
        s = server or Served(layout, list(faults), seed)
        c = OpcUaCell(s.url, timeout)
        opened.append((s, c))
        return c.home(), s
    yield connect
    for s, c in opened:
        c.close()
        s.stop()


def test_the_adapter_passes_check_cell_over_a_faulted_script(cells, nominal_items):
    script = nominal_items[:16]
    assert check_cell(lambda: cells(FAULTS, 2)[0], script) == list(CHECKS)


def test_readings_cross_the_wire_exactly(cells, layout, nominal_items):
    """Full float precision: the reading over OPC UA == the in-process one."""
    remote, _ = cells(FAULTS, 2)
    local = Cell(layout, FAULTS, seed=2)
    for i, (label, ops) in enumerate(nominal_items[:16], 1):
        remote.begin_task(i, label)
        local.begin_task(i, label)
        for op in ops:
            assert remote.execute(op) == local.execute(op)
        assert remote.presence() == local.presence()
        assert remote.assembled() == local.assembled()
        assert remote.t == local.t
    assert remote.fault_log == local.fault_log != []


def test_unknown_and_malformed_ops_are_rejected_with_the_cells_reason(cells):
    remote, _ = cells()
    with pytest.raises(UnknownOperation, match="unknown elementary operation 'fly'"):
        remote.execute(("fly",))
    with pytest.raises(UnknownOperation, match="bad arguments"):
        remote.execute(("ascend", 1, 2, 3))
    with pytest.raises(UnknownOperation):
        remote.execute(42)
    assert remote.execute(("ascend",)).op == ("ascend",)      # the link is fine


def state(remote):
    return remote._read_state()


def test_packml_held_on_an_internal_failure_and_back_to_execute(cells, nominal_items):
    remote, _ = cells(["toolbreak:gp_1"], 0)
    assert state(remote) == "Execute"
    stopped = None
    for i, (label, ops) in enumerate(nominal_items[:6], 1):
        remote.begin_task(i, label)
        for op in ops:
            r = remote.execute(op)
            if not r.completed:
                stopped = r
                break
        if stopped:
            break
    assert stopped is not None and state(remote) == "Held"
    remote.execute(("ascend",))                 # a recovery's op: Unhold sent first
    assert state(remote) == "Execute"


def test_packml_suspended_on_a_missing_input(cells, nominal_items):
    remote, _ = cells(["empty:feeder_sp"], 0)
    feeds = [(i, label, op) for i, (label, ops) in enumerate(nominal_items, 1) for op in ops if op[0] == "feed"]
    i, label, op = feeds[0]
    remote.begin_task(i, label)
    assert not remote.execute(op).completed
    assert state(remote) == "Suspended"
    remote.execute(("ascend",))
    assert state(remote) == "Execute"


def raw(url, coro_fn, timeout=20):
    """Run `coro_fn(client, idx)` with a plain asyncua client (a third party's)."""
    loop = LoopThread("test-raw-client")

    async def go():
        async with Client(url) as c:
            idx = await c.get_namespace_index(NAMESPACE)
            return await coro_fn(c, idx)
    try:
        return loop.run(go(), timeout)
    finally:
        loop.close()


def test_a_third_party_client_drives_the_packml_commands(layout):
    async def drive(c, idx):
        cell = c.get_node(ua.NodeId("Cell", idx))
        st = c.get_node(ua.NodeId("Cell.PackMLState", idx))
        seen = [await st.read_value()]
        with pytest.raises(ua.UaStatusCodeError):            # Execute needs Start first
            await cell.call_method(ua.NodeId("Cell.Execute", idx), '["ascend"]')
        err = await c.get_node(ua.NodeId("Cell.LastError", idx)).read_value()
        await cell.call_method(ua.NodeId("Cell.Start", idx))
        seen.append(await st.read_value())
        done, reading = await cell.call_method(ua.NodeId("Cell.Execute", idx), '["ascend"]')
        with pytest.raises(ua.UaStatusCodeError):            # Unhold is not accepted in Execute
            await cell.call_method(ua.NodeId("Cell.Unhold", idx))
        for cmd in ("Hold", "Unhold", "Suspend", "Unsuspend", "Stop", "Reset"):
            await cell.call_method(ua.NodeId(f"Cell.{cmd}", idx))
            seen.append(await st.read_value())
        await cell.call_method(ua.NodeId("Cell.Abort", idx))
        seen.append(await st.read_value())
        await cell.call_method(ua.NodeId("Cell.Clear", idx))
        seen.append(await st.read_value())
        return seen, err, done, reading
    with served(layout) as s:
        seen, err, done, reading = raw(s.url, drive)
    assert seen == ["Idle", "Execute", "Held", "Execute", "Suspended", "Execute", "Stopped", "Idle", "Aborted",
                    "Stopped"]
    assert "Start first" in err
    assert done is True and '"op": ["ascend"]' in reading


def test_subscriptions_deliver_packml_state_and_force_torque(layout):
    class Handler:
        def __init__(self):
            self.seen: dict[str, list] = {"PackMLState": [], "ForceTorque": []}

        def datachange_notification(self, node, val, data):
            self.seen[node.nodeid.Identifier.split(".")[-1]].append(val)

    async def watch(c, idx):
        h = Handler()
        sub = await c.create_subscription(20, h)
        await sub.subscribe_data_change([c.get_node(ua.NodeId("Cell.PackMLState", idx)),
                                         c.get_node(ua.NodeId("Cell.ForceTorque", idx))])
        await asyncio.sleep(0.3)
        cell = c.get_node(ua.NodeId("Cell", idx))
        await cell.call_method(ua.NodeId("Cell.Start", idx))
        await asyncio.sleep(0.3)
        await cell.call_method(ua.NodeId("Cell.Execute", idx), '["move_above", ["tool_place", "tp_1"]]')
        await asyncio.sleep(0.3)
        return h.seen
    with served(layout) as s:
        seen = raw(s.url, watch)
    assert seen["PackMLState"][0] == "Idle" and seen["PackMLState"][-1] == "Execute"
    assert len(seen["ForceTorque"]) >= 2 and len(seen["ForceTorque"][-1]) == 6


# -- bad input and faults of the link ---------------------------------------------------

@pytest.mark.parametrize("url", ["http://127.0.0.1:4840", "opc.tcp://127.0.0.1", "opc.tcp://:4840",
                                 "opc.tcp://127.0.0.1:99999", "127.0.0.1:4840", "opc.tcp://a b:1"])
def test_a_malformed_url_is_unavailable(url):
    with pytest.raises(CellUnavailable, match="not an OPC UA URL"):
        OpcUaCell(url)


def test_nothing_listening_is_unavailable():
    with pytest.raises(CellUnavailable, match="cannot connect"):
        OpcUaCell(f"opc.tcp://127.0.0.1:{free_port()}", 2)


def test_a_server_that_is_not_a_recall_cell_is_unavailable():
    loop = LoopThread("test-foreign")
    port = free_port()

    async def start():
        s = Server()
        await s.init()
        s.set_endpoint(f"opc.tcp://127.0.0.1:{port}/")
        await s.register_namespace("urn:someone:else")
        await s.start()
        return s
    s = loop.run(start(), 30)
    try:
        with pytest.raises(CellUnavailable, match="not a recall cell: the server has no namespace urn:recall:cell"):
            OpcUaCell(f"opc.tcp://127.0.0.1:{port}", 5)
    finally:
        loop.run(s.stop(), 10)
        loop.close()


class Garbage(CellServer):
    """A cell server whose Execute answers `answer` (a list of variants)."""

    answer: list = []

    async def execute(self, text):
        return self.answer


@pytest.mark.parametrize("answer, why", [
    ([ua.Variant(True, ua.VariantType.Boolean), ua.Variant("{not json", ua.VariantType.String)], "not valid JSON"),
    ([ua.Variant(True, ua.VariantType.Boolean), ua.Variant('{"op": ["ascend"]}', ua.VariantType.String)],
     "the reading has no completed"),
    ([ua.Variant(True, ua.VariantType.Boolean),
      ua.Variant('{"op": ["ascend"], "completed": true, "sim_time": 1.0, "duration": 0.5, "ft": [[1, 2]], '
                 '"presence": {"mates": {}}, "note": ""}', ua.VariantType.String)], "ft is not 15 samples of 6"),
    ([ua.Variant(True, ua.VariantType.Boolean),
      ua.Variant('{"op": ["descend"], "completed": true, "sim_time": 1.0, "duration": 0.5, "ft": [], '
                 '"presence": {"mates": {}}, "note": ""}', ua.VariantType.String)], "not of 'ascend'"),
    ([ua.Variant(True, ua.VariantType.Boolean),
      ua.Variant('{"op": ["ascend"], "completed": true, "sim_time": NaN, "duration": 0.5, "ft": [], '
                 '"presence": {"mates": {}}, "note": ""}', ua.VariantType.String)], "not valid JSON"),
    ([ua.Variant(7, ua.VariantType.Int32)], r"Execute answered .*, not \(Completed, Reading\)"),
    ([], r"not \(Completed, Reading\)"),
])
def test_garbage_from_execute_is_a_lost_cell_not_a_reading(layout, answer, why):
    from opcua_support import factory
    loop = LoopThread("test-garbage")
    server = Garbage(factory(layout), port=0)
    server.answer = answer
    loop.run(server.start(), 30)
    try:
        with OpcUaCell(server.url, 5) as c:
            c.home()
            c.begin_task(3, "assemble(x)")
            with pytest.raises(CellLost, match=why) as e:
                c.execute(("ascend",))
            assert e.value.task_index == 3 and e.value.task_label == "assemble(x)" and e.value.op == "ascend"
            with pytest.raises(CellLost):           # lost stays lost
                c.presence()
    finally:
        loop.run(server.stop(), 10)
        loop.close()


class Stalling(CellServer):
    """Execute never answers (a controller that hangs)."""

    async def execute(self, text):
        await asyncio.sleep(3600)


class Hanging(CellServer):
    """The connection drops in the middle of the elementary operation."""

    async def execute(self, text):
        for t in list(self.server.bserver.iserver.asyncio_transports):
            t.abort()
        await asyncio.sleep(0.5)
        return []


@pytest.mark.parametrize("kind, why", [(Stalling, "no answer within 1 s"), (Hanging, "the link failed")])
def test_a_silent_or_dropped_link_is_a_lost_cell_within_the_timeout(layout, kind, why):
    from opcua_support import factory
    loop = LoopThread("test-link")
    server = kind(factory(layout), port=0)
    loop.run(server.start(), 30)
    try:
        with OpcUaCell(server.url, 1.0) as c:
            c.home()
            c.begin_task(7, "pickup(x)")
            t0 = time.monotonic()
            with pytest.raises(CellLost, match=why) as e:
                c.execute(("ascend",))
            assert time.monotonic() - t0 < 4
            assert "during task operation 7 pickup(x) (elementary operation ascend)" in str(e.value)
    finally:
        loop.run(server.stop(), 10)
        loop.close()


def test_a_restarted_server_is_a_lost_cell(layout):
    first = Served(layout)
    port = first.server.port
    c = OpcUaCell(first.url, 2).home()
    try:
        c.begin_task(1, "t")
        c.execute(("ascend",))
        first.stop()
        second = Served(layout, port=port)
        try:
            with pytest.raises(CellLost, match="the link failed"):
                c.execute(("ascend",))
        finally:
            second.stop()
    finally:
        c.close()
