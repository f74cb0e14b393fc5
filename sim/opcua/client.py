"""`OpcUaCell`: `sim.protocol.CellProtocol` over OPC UA, the supervisor's side
of `recall cell serve` (or of a real controller that serves the same
address space, docs/cell.md).

Connecting checks that the server is a recall cell (its namespace and every
node the adapter calls), before anything runs: what is wrong then is
`CellUnavailable` (exit 2). `home()` brings the cell to a fresh start
through its PackML commands (Stop, Reset, Start: the simulator rebuilds its
cell at Reset). During a run every failure of the link -- no answer within
the timeout, the connection gone, a status or an answer that is not the
protocol's -- is `CellLost`, naming the task operation that was running;
the adapter does not reconnect (a cell whose state it lost sight of cannot
be trusted to be where the supervisor believes it is).

Per-call cost is kept to one round trip per elementary operation:
`begin_task` is sent in the same Call request as the next operation (the
OPC UA Call service runs a request's methods in order), and so is the
Unhold or Unsuspend that a stopped operation makes necessary. `t` is the
clock the cell last reported -- in every reading, and at each sensor read --
as the protocol says only `execute` moves it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from asyncua import Client, ua

from ..protocol import UnknownOperation, normalize_op
from ..readings import Reading, op_text
from . import handshake, wire
from .auth import PASSWORD_ENV, CredentialError, hide_in_logs, redact, split_user
from .errors import CellLost, CellUnavailable
from .link import CallerLoop
from .server import quiet_asyncua
from .space import NAMESPACE

DEFAULT_TIMEOUT = 10.0
URL = re.compile(r"opc\.tcp://(?:[A-Za-z0-9._-]{1,64}@)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9.-]+):(\d{1,5})(/[^\s]*)?")
CELL_NODES = ("Cell", "Cell.PackMLState", "Cell.LastError", "Cell.Assembled", "Cell.ForceTorque", "Cell.BeginTask",
              "Cell.Execute", "Cell.Sensors", "Cell.Snapshot", "Cell.Stop", "Cell.Clear", "Cell.Reset", "Cell.Start",
              "Cell.Unhold", "Cell.Unsuspend")
SIMULATION_NODES = ("Simulation", "Simulation.Configure", "Simulation.FaultLog")
RESUME = {"Held": "Unhold", "Suspended": "Unsuspend"}


def check_url(url: str) -> str:
    """The URL, if it is opc.tcp://[USER@]HOST:PORT[/PATH] (CellUnavailable
    otherwise: a password in it too, and the message shows it redacted)."""
    try:
        split_user(url)
    except CredentialError as e:
        raise CellUnavailable(str(e)) from None
    m = URL.fullmatch(url)
    if not m or not 0 < int(m.group(2)) < 65536:
        raise CellUnavailable(f"--cell {redact(url)!r}: not an OPC UA URL (expected opc.tcp://[USER@]HOST:PORT, "
                              f"e.g. opc.tcp://127.0.0.1:4840)")
    return url


@dataclass(frozen=True)
class ClientSecurity:
    """Basic256Sha256 Sign&Encrypt: the client's certificate and key, and
    the server's certificate, which the server must present (pinned)."""

    certificate: Path
    private_key: Path
    server_certificate: Path


class OpcUaCell:
    """A remote cell, driven through its OPC UA methods. With a user in the
    URL (opc.tcp://USER@HOST:PORT), `password` is sent for it."""

    def __init__(self, url: str, timeout: float = DEFAULT_TIMEOUT, security: ClientSecurity | None = None,
                 password: str | None = None) -> None:
        self.url = check_url(url)
        self.user, bare = split_user(url)
        if self.user is None and password is not None:
            raise CellUnavailable(f"{self.url}: a password but no user name: give it in the URL, "
                                  f"opc.tcp://USER@HOST:PORT")
        if self.user is not None and not password:
            raise CellUnavailable(f"{self.url}: no password for user {self.user}: give --cell-password-file FILE "
                                  f"or set ${PASSWORD_ENV}")
        self.timeout = timeout
        self._t = 0.0
        self._state = "Idle"
        self._task = (0, "")
        self._pending: list[ua.CallMethodRequest] = []   # BeginTask, sent with the next call
        self._lost: CellLost | None = None
        self.simulated = False
        quiet_asyncua()
        self._nodes: dict[str, ua.NodeId] = {}
        self._thread = CallerLoop()
        self._bare = bare                                 # the URL asyncua is given: no user in it
        self._client = Client(bare, timeout=timeout)
        if self.user is not None and password is not None:
            hide_in_logs(password)
            self._client.set_user(self.user)
            self._client.set_password(password)
        try:
            self._thread.run(self._connect(security), 2 * timeout + 5)
        except TimeoutError:
            self.close()
            raise CellUnavailable(f"{self.url}: cannot connect: no answer within {2 * timeout + 5:g} s") from None
        except BaseException:
            self.close()
            raise

    # -- connecting -----------------------------------------------------------------
    async def _connect(self, security: ClientSecurity | None) -> None:
        c = self._client
        try:
            if security is not None:
                from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
                for what, path in (("certificate", security.certificate), ("private key", security.private_key),
                                   ("server certificate", security.server_certificate)):
                    if not Path(path).is_file():
                        raise CellUnavailable(f"--cell-{what.replace(' ', '-')} {path}: no such file")
                why = await handshake.pinned_mismatch(self._bare, Path(security.server_certificate), self.timeout)
                if why:
                    raise CellUnavailable(f"{self.url}: {why}")
                await c.set_security(SecurityPolicyBasic256Sha256, str(security.certificate),
                                     str(security.private_key), server_certificate=str(security.server_certificate))
            await c.connect()
        except CellUnavailable:
            raise
        except Exception as e:
            why = handshake.refusal(e, self.user, security is not None)
            if not why and security is None and not isinstance(e, TimeoutError):
                why = await handshake.unsecured_refused(self._bare, min(self.timeout, 2.0))
            raise CellUnavailable(f"{self.url}: {why or 'cannot connect: ' + _why(e)}") from None
        try:
            namespaces = await c.get_namespace_array()
        except Exception as e:
            raise CellUnavailable(f"{self.url}: cannot read the server's namespaces: {_why(e)}") from None
        if NAMESPACE not in namespaces:
            await self._disconnect()
            raise CellUnavailable(f"{self.url}: not a recall cell: the server has no namespace {NAMESPACE} "
                                  f"(it has {', '.join(map(str, namespaces))})")
        self.idx = namespaces.index(NAMESPACE)
        found = await self._existing(CELL_NODES + SIMULATION_NODES)
        missing = [n for n in CELL_NODES if n not in found]
        if missing:
            await self._disconnect()
            raise CellUnavailable(f"{self.url}: not a recall cell: no node {', '.join(missing)} in {NAMESPACE}")
        self.simulated = all(n in found for n in SIMULATION_NODES)

    async def _existing(self, paths: tuple[str, ...]) -> set[str]:
        params = ua.ReadParameters()
        for p in paths:
            rv = ua.ReadValueId()
            rv.NodeId = self.node(p)
            rv.AttributeId = ua.AttributeIds.BrowseName
            params.NodesToRead.append(rv)
        results = await self._client.uaclient.read(params)
        return {p for p, r in zip(paths, results) if r.StatusCode.is_good()}

    def node(self, path: str) -> ua.NodeId:
        """The node id of a path (made once: hundreds of calls name the same few)."""
        nid = self._nodes.get(path)
        if nid is None:
            nid = self._nodes[path] = ua.NodeId(path, self.idx)
        return nid

    def home(self) -> OpcUaCell:
        """A fresh start: Clear, Stop, Reset, Start in one request (those
        the state refuses do nothing), then the cell must be in Execute."""
        self._pending = []
        results = self._call([self._request(c) for c in ("Clear", "Stop", "Reset", "Start")], "Reset")
        state = self._read_state()
        if state != "Execute":
            why = "; ".join(self._last_error() for r in results[-2:] if not r.StatusCode.is_good())
            raise CellLost(self.url, f"the cell did not start: it is {state}" + (f" ({why})" if why else ""))
        self._state = state
        self._task = (0, "")
        self.presence()
        return self

    def configure(self, faults: list[str], seed: int) -> OpcUaCell:
        """Give a simulated cell new faults and seed, then a fresh start
        (a campaign's product); ValueError when the cell refuses them."""
        if not self.simulated:
            raise CellUnavailable(f"{self.url}: the cell has no Simulation object: it cannot be given faults")
        req = self._request("Configure", ua.Variant(list(faults), ua.VariantType.String),
                            ua.Variant(seed, ua.VariantType.Int32), parent="Simulation")
        (r,) = self._call([req], "Configure")
        if not r.StatusCode.is_good():
            raise ValueError(self._last_error() or r.StatusCode.name)
        return self.home()

    # -- the protocol ---------------------------------------------------------------
    @property
    def t(self) -> float:
        return self._t

    def begin_task(self, index: int, label: str) -> None:
        self._task = (index, label)
        self._pending = [self._request("BeginTask", ua.Variant(int(index), ua.VariantType.Int32),
                                       ua.Variant(str(label), ua.VariantType.String))]

    def execute(self, op: Any) -> Reading:
        t = normalize_op(op)
        text = wire.encode_op(t)
        what = op_text(t)
        before = [self._request(RESUME[self._state])] if self._state in RESUME else []
        requests = before + self._take_pending() + [self._request("Execute", ua.Variant(text, ua.VariantType.String))]
        results = self._call(requests, what)
        for r in results[:-1]:
            self._check(r, "Unhold" if before and r is results[0] else "BeginTask", what)
        if before:
            self._state = "Execute"
        r = results[-1]
        if r.StatusCode.value == ua.StatusCodes.BadInvalidArgument:
            raise UnknownOperation(self._last_error() or f"the cell does not implement {what}")
        self._check(r, "Execute", what)
        out = r.OutputArguments or []
        if len(out) != 2 or not isinstance(out[0].Value, bool) or not isinstance(out[1].Value, str):
            raise self._lost_now(f"Execute answered {_shown(out)}, not (Completed, Reading)", what)
        try:
            reading = wire.decode_reading(out[1].Value, t)
        except wire.WireError as e:
            raise self._lost_now(f"a bad answer to Execute: {e}", what) from None
        if reading.completed != out[0].Value:
            raise self._lost_now("Execute's Completed and its reading's disagree", what)
        if reading.sim_time < self._t:
            raise self._lost_now(f"the cell's clock went back from {self._t!r} to {reading.sim_time!r}", what)
        self._t = reading.sim_time
        if not reading.completed:
            self._state = self._read_state()
        return reading

    def presence(self) -> dict[str, Any]:
        return self._sensors()[1]

    def assembled(self) -> list[str]:
        return self._sensors()[2]

    def snapshot(self) -> dict[str, Any]:
        text = self._single("Snapshot", "Snapshot")
        try:
            value = wire.loads(text, "the snapshot")
        except wire.WireError as e:
            raise self._lost_now(str(e)) from None
        if not isinstance(value, dict):
            raise self._lost_now("the snapshot is not an object")
        return value

    @property
    def fault_log(self) -> list[tuple[int, str]]:
        """The faults that acted (ground truth, for scoring): a simulated cell's; none for a real one."""
        if not self.simulated:
            return []
        try:
            return wire.decode_fault_log(self._single("FaultLog", "FaultLog", parent="Simulation"))
        except wire.WireError as e:
            raise self._lost_now(str(e)) from None

    @property
    def frames(self) -> list[dict[str, Any]]:
        return []

    def _sensors(self) -> tuple[float, dict[str, Any], list[str]]:
        try:
            clock, presence, assembled = wire.decode_sensors(self._single("Sensors", "Sensors"))
        except wire.WireError as e:
            raise self._lost_now(str(e)) from None
        self._t = clock
        return clock, presence, assembled

    # -- calls ------------------------------------------------------------------------
    def _request(self, method: str, *args: ua.Variant, parent: str = "Cell") -> ua.CallMethodRequest:
        req = ua.CallMethodRequest()
        req.ObjectId = self.node(parent)
        req.MethodId = self.node(f"{parent}.{method}")
        req.InputArguments = list(args)
        return req

    def _take_pending(self) -> list[ua.CallMethodRequest]:
        pending, self._pending = self._pending, []
        return pending

    def _single(self, method: str, what: str, parent: str = "Cell") -> str:
        """The one String output of a method without arguments (pending BeginTask first)."""
        results = self._call(self._take_pending() + [self._request(method, parent=parent)], what)
        for r in results[:-1]:
            self._check(r, "BeginTask", what)
        r = results[-1]
        self._check(r, method, what)
        out = r.OutputArguments or []
        if len(out) != 1 or not isinstance(out[0].Value, str):
            raise self._lost_now(f"{method} answered {_shown(out)}, not one string", what)
        return out[0].Value

    def _call(self, requests: list[ua.CallMethodRequest], what: str) -> list[ua.CallMethodResult]:
        if self._lost is not None:
            raise self._lost
        try:
            results = self._thread.run(self._client.uaclient.call(requests), self.timeout + 1)
        except TimeoutError:
            raise self._lost_now(f"no answer within {self.timeout:g} s", what) from None
        except Exception as e:
            raise self._lost_now(f"the link failed: {_why(e)}", what) from None
        if not isinstance(results, list) or len(results) != len(requests):
            raise self._lost_now(f"{len(requests)} calls were answered with {_shown(results)}", what)
        return results

    def _check(self, r: ua.CallMethodResult, method: str, what: str) -> None:
        if not r.StatusCode.is_good():
            why = self._last_error() if self._lost is None else ""
            raise self._lost_now(f"the cell refused {method} ({r.StatusCode.name})" + (f": {why}" if why else ""),
                                 what)

    def _read_value(self, path: str) -> Any:
        if self._lost is not None:
            raise self._lost
        try:
            return self._thread.run(self._client.get_node(self.node(path)).read_value(), self.timeout + 1)
        except TimeoutError:
            raise self._lost_now(f"no answer within {self.timeout:g} s reading {path}") from None
        except Exception as e:
            raise self._lost_now(f"the link failed reading {path}: {_why(e)}") from None

    def _read_state(self) -> str:
        state = self._read_value("Cell.PackMLState")
        if not isinstance(state, str):
            raise self._lost_now(f"PackMLState is {_shown(state)}, not a state name")
        return state

    def _last_error(self) -> str:
        try:
            text = self._read_value("Cell.LastError")
        except CellLost:
            return ""
        return text[:500] if isinstance(text, str) else ""

    def _lost_now(self, reason: str, op: str = "") -> CellLost:
        index, label = self._task
        self._lost = CellLost(self.url, reason, index, label, op)
        return self._lost

    # -- closing ----------------------------------------------------------------------
    async def _disconnect(self) -> None:
        try:
            await self._client.disconnect()
        except Exception:            # the link is already gone: nothing to close
            pass

    def close(self) -> None:
        """Disconnect (quickly, whatever state the link is in) and stop the loop."""
        try:
            self._thread.run(self._disconnect(), 2.0)
        except (TimeoutError, RuntimeError):
            pass
        self._thread.close()

    def __enter__(self) -> OpcUaCell:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _why(e: BaseException) -> str:
    text = " ".join(str(e).split())[:300]
    return f"{type(e).__name__}: {text}" if text else type(e).__name__


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 120 else text[:117] + "..."

