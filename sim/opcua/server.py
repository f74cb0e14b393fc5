"""The simulated cell served over OPC UA (`recall cell serve`).

One `sim.Cell` lives in the server's event loop; every method call runs to
its end before the next is taken, so the cell sees the calls in the order a
client sent them (an elementary operation blocks the loop for its few
milliseconds of physics). The faults and the seed are set when the server is
made -- the cell's secret, as in-process -- and the cell is rebuilt from
them by the PackML Reset, so that every supervised product starts from the
same cell. The `Simulation` object (Configure, FaultLog) is what a simulator
has and a real controller would not: a campaign gives each product its
faults through it, and the faults that acted are read from it for scoring.

Errors are OPC UA status codes, as a client expects (BadInvalidArgument for
an op the cell does not implement, BadInvalidState for a command the PackML
state refuses, BadTypeMismatch for wrongly typed arguments); the text
saying why is in the variable `Cell.LastError`.
"""
from __future__ import annotations

import asyncio
import json
import logging
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from asyncua import Server, ua

from ..protocol import UnknownOperation
from ..readings import Reading
from . import wire
from .auth import Admission, Credentials, hide_in_logs
from .packml import COMMANDS, PackML, StateError
from .space import NAMESPACE, Variables, argument, node_id

CellFactory = Callable[[list[str], int], Any]     # (fault specs, seed) -> a fresh cell; ValueError if bad
MissingInput = Callable[[Any, tuple, Reading], bool]
V = ua.VariantType
SENSOR_PERIOD = 0.02          # s between an operation and the write of the sensor variables (`_sensors_changed`)
LOOPBACK = ("127.0.0.1", "localhost", "::1")


def quiet_asyncua() -> None:
    """asyncua logs its own view of every refused call and lost link; recall
    says what went wrong itself (-vv shows asyncua's log)."""
    if logging.getLogger().getEffectiveLevel() > logging.DEBUG:
        logging.getLogger("asyncua").setLevel(logging.CRITICAL)


def sim_missing_input(cell: Any, op: tuple, reading: Reading) -> bool:
    """The simulated controller's own stock count: a feed stopped with the
    feeder's stock at 0 lacks an input (PackML Suspended); any other stop is
    an internal failure (Held)."""
    stock = getattr(getattr(cell, "world", None), "feeder_stock", {})
    return op[0] == "feed" and len(op) > 1 and stock.get(op[1], 1) <= 0


@dataclass
class Security:
    """Basic256Sha256 Sign&Encrypt with this certificate and key; clients
    authenticate with a certificate in `trusted` (empty: any that can sign)."""

    certificate: Path
    private_key: Path
    trusted: list[Path] = field(default_factory=list)


_INTEGERS = {t.value for t in (V.SByte, V.Byte, V.Int16, V.UInt16, V.Int32, V.UInt32, V.Int64, V.UInt64)}


def _fits(a: Any, want: ua.Argument) -> bool:
    """Is the variant the argument's type? An integer of any width fits an
    Int32 in range (a generic client sends Python ints as Int64)."""
    if not isinstance(a, ua.Variant) or (want.ValueRank == 1) != isinstance(a.Value, list):
        return False
    kind = want.DataType.Identifier
    if kind == V.Int32.value and a.VariantType.value in _INTEGERS:
        return isinstance(a.Value, int) and -2**31 <= a.Value < 2**31
    return a.VariantType.value == kind


class BadCall(Exception):
    """A call refused with a status code and a reason (written to LastError)."""

    def __init__(self, code: int, reason: str):
        self.code = code
        super().__init__(reason)


class CellServer:
    """An OPC UA server in front of one simulated cell."""

    def __init__(self, factory: CellFactory, faults: list[str] | None = None, seed: int = 0, *,
                 host: str = "127.0.0.1", port: int = 4840, security: Security | None = None,
                 credentials: Credentials | None = None,
                 missing_input: MissingInput = sim_missing_input) -> None:
        self.factory = factory
        self.faults = list(faults or [])
        self.seed = seed
        self.host = host
        self.port = port
        self.security = security
        self.credentials = credentials
        self.missing_input = missing_input
        self.cell = factory(self.faults, seed)
        self.packml = PackML(on_enter=self._entered, on_reset=self._rebuild)
        self.server: Server | None = None
        self.vars: Variables | None = None
        self._pending_state: list[str] = []
        self._sensors: tuple[Reading, list[str]] | None = None     # to be written (`_sensors_changed`)
        self._publishing: asyncio.Task[None] | None = None

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"opc.tcp://{host}:{self.port}"

    # -- lifecycle ------------------------------------------------------------------
    async def start(self) -> None:
        """Build the address space and listen (OSError if the port is taken)."""
        quiet_asyncua()
        s = self.server = Server()
        await s.init()
        s.set_server_name("recall simulated assembly cell")
        await s.set_application_uri(f"{NAMESPACE}:server")
        s.set_endpoint(f"{self.url}/")
        if self.security is None:
            s.set_security_policy([ua.SecurityPolicyType.NoSecurity])
            trusted: list[bytes] = []
        else:
            trusted = await self._secure(s, self.security)
        if self.credentials is not None:
            hide_in_logs(self.credentials.password)
            s.set_identity_tokens([ua.UserNameIdentityToken])       # no anonymous session
        if self.credentials is not None or trusted:
            s.iserver.set_user_manager(Admission(self.credentials, trusted))
        idx = await s.register_namespace(NAMESPACE)
        await self._build(s, idx)
        await s.start()
        if self.port == 0 and s.bserver is not None:
            self.port = s.bserver.port

    async def _secure(self, s: Server, sec: Security) -> list[bytes]:
        """Sign&Encrypt only; the trusted clients' certificates (DER)."""
        from asyncua.crypto import uacrypto
        from asyncua.crypto.permission_rules import SimpleRoleRuleset
        await s.load_certificate(str(sec.certificate))
        await s.load_private_key(str(sec.private_key))
        s.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt],
                              permission_ruleset=SimpleRoleRuleset())
        return [uacrypto.der_from_x509(await uacrypto.load_certificate(str(c))) for c in sec.trusted]

    async def stop(self) -> None:
        if self._publishing is not None:
            self._publishing.cancel()
            self._publishing = None
        if self.server is not None:
            await self.server.stop()
            self.server = None

    # -- the address space ----------------------------------------------------------
    async def _build(self, s: Server, idx: int) -> None:
        cell = await s.nodes.objects.add_object(node_id(idx, "Cell"), ua.QualifiedName("Cell", idx))
        v = self.vars = Variables(s, idx)
        await v.add(cell, "Cell.PackMLState", "PackMLState", ua.Variant(self.packml.state, V.String))
        await v.add(cell, "Cell.ForceTorque", "ForceTorque", ua.Variant([0.0] * 6, V.Double))
        await v.add(cell, "Cell.Assembled", "Assembled", ua.Variant(list(self.cell.assembled()), V.String))
        await v.add(cell, "Cell.TaskIndex", "TaskIndex", ua.Variant(0, V.Int32))
        await v.add(cell, "Cell.TaskLabel", "TaskLabel", ua.Variant("", V.String))
        await v.add(cell, "Cell.Clock", "Clock", ua.Variant(float(self.cell.t), V.Double))
        await v.add(cell, "Cell.LastError", "LastError", ua.Variant("", V.String))
        presence = await cell.add_folder(node_id(idx, "Cell.Presence"), ua.QualifiedName("Presence", idx))
        await v.add_presence(presence, "Cell.Presence", self.cell.presence())

        async def method(parent: Any, name: str, handler: Callable[..., Awaitable[list[ua.Variant]]],
                         inputs: list[ua.Argument], outputs: list[ua.Argument], path: str) -> None:
            async def call(_parent: ua.NodeId, *args: ua.Variant) -> Any:
                try:
                    if len(args) != len(inputs):
                        raise BadCall(ua.StatusCodes.BadArgumentsMissing if len(args) < len(inputs)
                                      else ua.StatusCodes.BadTooManyArguments,
                                      f"{name} takes {len(inputs)} arguments, not {len(args)}")
                    for a, want in zip(args, inputs):
                        if not _fits(a, want):
                            raise BadCall(ua.StatusCodes.BadTypeMismatch, f"argument {want.Name} has the wrong "
                                                                           f"type")
                    out = await handler(*(a.Value for a in args))
                    await v.set("Cell.LastError", ua.Variant("", V.String))
                    return out
                except BadCall as e:
                    await v.set("Cell.LastError", ua.Variant(f"{name}: {e}", V.String))
                    return ua.StatusCode(e.code)
            await parent.add_method(node_id(idx, path), ua.QualifiedName(name, idx), call, inputs, outputs)

        await method(cell, "BeginTask", self.begin_task,
                     [argument("Index", V.Int32, "the task operation's number (1-based)"),
                      argument("Label", V.String, "the task operation, as the kb writes it")], [], "Cell.BeginTask")
        await method(cell, "Execute", self.execute,
                     [argument("Op", V.String, 'the elementary operation as a JSON array, e.g. ["ascend"]')],
                     [argument("Completed", V.Boolean, "false: the controller stopped the operation"),
                      argument("Reading", V.String, "the reading as JSON: op, completed, sim_time, duration, "
                                                    "ft (15 x 6), presence, note")], "Cell.Execute")
        await method(cell, "Sensors", self.sensors, [],
                     [argument("Sensors", V.String, "JSON: clock, presence, assembled")], "Cell.Sensors")
        await method(cell, "Snapshot", self.snapshot, [],
                     [argument("Snapshot", V.String, "JSON: the cell drawn as plain data")], "Cell.Snapshot")
        for command in COMMANDS:
            await method(cell, command, self._command(command), [], [], f"Cell.{command}")
        sim = await s.nodes.objects.add_object(node_id(idx, "Simulation"), ua.QualifiedName("Simulation", idx))
        await method(sim, "Configure", self.configure,
                     [argument("Faults", V.String, "fault specs (recall supervise --help)", array=True),
                      argument("Seed", V.Int32, "the seed of the sensor noise and the fault timing")], [],
                     "Simulation.Configure")
        await method(sim, "FaultLog", self.fault_log, [],
                     [argument("FaultLog", V.String, "JSON: [task index, fault spec] of each fault that acted "
                                                     "(ground truth, for scoring)")], "Simulation.FaultLog")

    # -- the methods ----------------------------------------------------------------
    async def begin_task(self, index: int, label: str) -> list[ua.Variant]:
        self.cell.begin_task(index, label)
        assert self.vars is not None
        await self.vars.set("Cell.TaskIndex", ua.Variant(index, V.Int32))
        await self.vars.set("Cell.TaskLabel", ua.Variant(label, V.String))
        return []

    async def execute(self, text: str) -> list[ua.Variant]:
        try:
            self.packml.check_running()
        except StateError as e:
            raise BadCall(ua.StatusCodes.BadInvalidState, str(e)) from None
        try:
            op = wire.decode_op(text)
            r = self.cell.execute(op)
        except UnknownOperation as e:
            raise BadCall(ua.StatusCodes.BadInvalidArgument, str(e)) from None
        mates = r.presence.get("mates", {})
        self.packml.operation_ran(r.completed, not r.completed and self.missing_input(self.cell, op, r),
                                  bool(mates) and all(mates.values()))
        await self._flush_state()
        self._sensors_changed(r, [c for c, on in mates.items() if on])
        return [ua.Variant(r.completed, V.Boolean), ua.Variant(wire.encode_reading(r), V.String)]

    def _sensors_changed(self, r: Reading, assembled: list[str]) -> None:
        """The sensor variables (ForceTorque, Clock, Assembled, Presence)
        are written SENSOR_PERIOD after an operation, with the values of the
        last operation by then: the answer goes out first, and a supervisor
        sending an operation every few milliseconds does not pay for
        variables it never reads. (The PackML state, which a line controller
        acts on, is written at once.) A subscriber sees the same: OPC UA
        samples and queues a value per publishing interval."""
        self._sensors = (r, assembled)
        if self._publishing is None or self._publishing.done():
            self._publishing = asyncio.get_running_loop().create_task(self._publish_soon())

    async def _publish_soon(self) -> None:
        await asyncio.sleep(SENSOR_PERIOD)
        pending, self._sensors = self._sensors, None
        if pending is not None:
            await self._publish(*pending)

    async def _publish(self, r: Reading, assembled: list[str]) -> None:
        """The sensor variables after an operation (`assembled` is what the
        mates report, as Sensors.assembled: the sensors are not read again)."""
        v = self.vars
        assert v is not None
        await v.set("Cell.ForceTorque", ua.Variant([float(x) for x in r.ft[-1]], V.Double))
        await v.set("Cell.Assembled", ua.Variant(assembled, V.String))
        await v.set("Cell.Clock", ua.Variant(float(r.sim_time), V.Double))
        await v.set_presence(r.presence)

    async def sensors(self) -> list[ua.Variant]:
        presence = self.cell.presence()
        assembled = [c for c, on in presence.get("mates", {}).items() if on]      # what assembled() is
        return [ua.Variant(wire.encode_sensors(self.cell.t, presence, assembled), V.String)]

    async def snapshot(self) -> list[ua.Variant]:
        return [ua.Variant(json.dumps(self.cell.snapshot(), allow_nan=False), V.String)]

    def _command(self, name: str) -> Callable[[], Awaitable[list[ua.Variant]]]:
        async def run() -> list[ua.Variant]:
            try:
                self.packml.command(name)
            except StateError as e:
                raise BadCall(ua.StatusCodes.BadInvalidState, str(e)) from None
            except ValueError as e:              # the factory refused the configuration at Reset
                raise BadCall(ua.StatusCodes.BadConfigurationError, str(e)) from None
            await self._flush_state()
            return []
        return run

    async def configure(self, faults: list[str], seed: int) -> list[ua.Variant]:
        """New faults and seed, used from the next Reset on (checked now)."""
        if not all(isinstance(f, str) for f in faults) or seed < 0:
            raise BadCall(ua.StatusCodes.BadInvalidArgument, "faults must be strings and the seed 0 or more")
        try:
            self.factory(list(faults), seed)
        except ValueError as e:
            raise BadCall(ua.StatusCodes.BadInvalidArgument, str(e)) from None
        self.faults, self.seed = list(faults), seed
        return []

    async def fault_log(self) -> list[ua.Variant]:
        log = [[i, spec] for i, spec in getattr(self.cell, "fault_log", [])]
        return [ua.Variant(json.dumps(log), V.String)]

    # -- state ----------------------------------------------------------------------
    def _rebuild(self) -> None:
        self.cell = self.factory(self.faults, self.seed)

    def _entered(self, state: str) -> None:
        self._pending_state.append(state)

    async def _flush_state(self) -> None:
        """Write the states entered since the last write, in order (a
        subscriber sampling fast enough sees the acting states too)."""
        states, self._pending_state = self._pending_state, []
        assert self.vars is not None
        for state in states:
            await self.vars.set("Cell.PackMLState", ua.Variant(state, V.String))
        if states and states[-1] == "Idle":           # Reset: the new cell's sensors
            await self._publish_cell()

    async def _publish_cell(self) -> None:
        """The new cell's sensors, at once (a write pending from the old one is dropped)."""
        self._sensors = None
        v = self.vars
        assert v is not None
        await v.set("Cell.Assembled", ua.Variant(list(self.cell.assembled()), V.String))
        await v.set("Cell.Clock", ua.Variant(float(self.cell.t), V.Double))
        await v.set("Cell.ForceTorque", ua.Variant([0.0] * 6, V.Double))
        await v.set_presence(self.cell.presence())
