"""What makes a call over OPC UA cheap must not change what it means: the
client's loop runs in the caller's thread yet times out and keeps the link
alive between calls; the server writes only the sensor variables that
changed, shortly after the answer, and a Reset drops a pending write of
the old cell; a reading's F/T trace is checked as strictly on the fast path."""
from __future__ import annotations

import asyncio
import threading
import time

import pytest

pytest.importorskip("asyncua")

from asyncua import ua
from opcua_support import served

from recall.sim.opcua import wire
from recall.sim.opcua.client import OpcUaCell
from recall.sim.opcua.link import CallerLoop
from recall.sim.opcua.server import SENSOR_PERIOD


@pytest.fixture
def loop():
    lp = CallerLoop(idle=0.05)
    yield lp
    lp.close()


def test_a_call_runs_in_the_callers_thread(loop):
    async def where():
        return threading.current_thread()
    assert loop.run(where(), 5) is threading.current_thread()


def test_a_call_that_takes_too_long_is_a_timeout_and_the_loop_goes_on(loop):
    with pytest.raises(TimeoutError, match="no answer within 0.1 s"):
        loop.run(asyncio.sleep(10), 0.1)

    async def answer():
        return 42
    assert loop.run(answer(), 1) == 42


def test_the_keeper_runs_the_loop_while_the_caller_is_idle(loop):
    """Keep-alive reads and channel renewal are tasks of the loop: they must
    run while the supervisor thinks, and the next call still gets the loop."""
    ticks: list[str] = []

    async def background():
        while True:
            ticks.append(threading.current_thread().name)
            await asyncio.sleep(0.01)

    async def start():
        return asyncio.get_running_loop().create_task(background())
    task = loop.run(start(), 1)
    before = len(ticks)
    time.sleep(0.5)                      # the caller is busy elsewhere
    assert len(ticks) - before > 5 and loop.keeper.name in ticks

    async def stop():
        task.cancel()
        return threading.current_thread()
    t0 = time.monotonic()
    assert loop.run(stop(), 1) is threading.current_thread()
    assert time.monotonic() - t0 < 0.5


def test_the_sensor_variables_follow_the_last_operation(layout):
    """Written SENSOR_PERIOD after the answer, with the last operation's values;
    the PackML state at once."""
    with served(layout) as s, OpcUaCell(s.url, 5) as c:
        c.home()
        reading = None
        for op in (("move_above", ("tool_place", "tp_1")), ("descend",), ("ascend",)):
            reading = c.execute(op)
        time.sleep(SENSOR_PERIOD + 0.2)
        assert c._read_value("Cell.ForceTorque") == list(reading.ft[-1])
        assert c._read_value("Cell.Clock") == reading.sim_time
        assert c._read_value("Cell.Presence.quill_z") == reading.presence["quill_z"]
        c.home()                                 # a Reset: the new cell's values, not a stale write
        time.sleep(SENSOR_PERIOD + 0.2)
        assert c._read_value("Cell.ForceTorque") == [0.0] * 6
        assert c._read_value("Cell.Clock") == c.t


def test_only_the_presence_sensors_that_changed_are_written(layout):
    with served(layout) as s:
        v = s.server.vars
        writes: list[str] = []
        real = v.set

        async def counting(path, value):
            writes.append(path)
            await real(path, value)
        v.set = counting
        presence = s.server.cell.presence()

        def set_presence(p):
            s.thread.run(v.set_presence(p), 5)
        set_presence(presence)
        assert writes == []
        changed = {**presence, "in_position": not presence["in_position"],
                   "feeders": {**presence["feeders"]}}
        feeder = next(iter(changed["feeders"]))
        changed["feeders"][feeder] = {**changed["feeders"][feeder], "slot": not presence["feeders"][feeder]["slot"]}
        set_presence(changed)
        assert sorted(writes) == sorted(["Cell.Presence.in_position", f"Cell.Presence.feeders.{feeder}.slot"])
        value = s.thread.run(s.server.server.get_node(v.ids["Cell.Presence.in_position"]).read_value(), 5)
        assert value is changed["in_position"]


def reading_text(ft) -> str:
    import json
    return json.dumps({"op": ["ascend"], "completed": True, "sim_time": 1.0, "duration": 0.5, "ft": ft,
                       "presence": {"mates": {}}, "note": ""})


def test_the_ft_trace_is_checked_value_by_value_off_the_fast_path():
    floats = [[0.25] * 6 for _ in range(15)]
    assert wire.decode_reading(reading_text(floats), ("ascend",)).ft[0] == (0.25,) * 6
    ints = [[1] * 6 for _ in range(15)]
    assert wire.decode_reading(reading_text(ints), ("ascend",)).ft[0] == (1,) * 6
    huge = reading_text(floats).replace("0.25", "1e999", 1)        # JSON that reads as infinity
    with pytest.raises(wire.WireError, match="an ft value is inf, not a finite number"):
        wire.decode_reading(huge, ("ascend",))
    for bad in ("true", '"1"', "null"):
        text = reading_text(floats).replace("0.25", bad, 1)
        with pytest.raises(wire.WireError, match="not a finite number"):
            wire.decode_reading(text, ("ascend",))


def test_node_ids_are_made_once(layout):
    with served(layout) as s, OpcUaCell(s.url, 5) as c:
        assert c.node("Cell.Execute") is c.node("Cell.Execute")
        assert c.node("Cell.Execute") == ua.NodeId("Cell.Execute", c.idx)
