"""`recall cell serve`: the simulated cell as an OPC UA server.

The cell of the kb's layout, with the --fault faults and the --seed seed
(the cell's secret: a supervisor sees only its sensors), served at
opc.tcp://HOST:PORT in the namespace urn:recall:cell (docs/cell.md: the
address space, the PackML state machine, a client in a few lines). A
supervisor drives it with `recall supervise --cell opc.tcp://HOST:PORT`;
the PackML Reset rebuilds the cell, so each supervised product starts from
the same cell. It serves until Ctrl-C or SIGTERM (exit 0).

Security: the server binds to the loopback address unless --host says
otherwise. On any other address it refuses to start (exit 2) without
--certificate and --private-key (Basic256Sha256 Sign&Encrypt) and a way to
tell its clients -- --trust (only clients presenting those certificates)
or --user NAME --password-file FILE (a client connects as
opc.tcp://NAME@HOST:PORT with the password) -- unless --insecure is given,
which prints a warning. The password is read from FILE's first line, never
from the command line, and FILE must be readable by its owner only
(chmod 600). --port 0 takes a free port; the first line printed names the
URL (--json: {url, problem, security, authentication, faults, seed}).
"""
from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path
from typing import Any

from . import exitcodes, options
from .cell_wiring import UsageError

EXIT_CODES = exitcodes.ExitCodes(
    (exitcodes.OK, "the server was stopped (Ctrl-C or SIGTERM)"),
    (exitcodes.USAGE, "bad input: a fault, the port in use, a non-loopback address without security, a "
                      "certificate, a user name or password file; or asyncua missing"),
)


def register(sub: argparse._SubParsersAction) -> None:
    from recall.sim.faults import FAULT_HELP
    p = sub.add_parser("cell", help="the simulated cell as an OPC UA endpoint (recall cell serve)",
                       description="The simulated cell as an OPC UA endpoint: `recall cell serve --help`.")
    cmds = p.add_subparsers(dest="cell_command", metavar="SUBCOMMAND", required=True)
    s = cmds.add_parser("serve", help="serve the simulated cell over OPC UA until Ctrl-C",
                        description=__doc__, epilog="fault specs (--fault, repeatable):\n" + FAULT_HELP,
                        formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("--host", default="127.0.0.1",
                   help="the address to listen on (default 127.0.0.1; any other needs security or --insecure)")
    s.add_argument("--port", type=port_number, default=4840, help="the TCP port (default 4840; 0: a free one)")
    options.add_problem(s)
    options.add_seed(s, 0)
    options.add_fault(s)
    options.add_kb(s)
    s.add_argument("--certificate", metavar="FILE", help="the server's certificate (PEM or DER): Basic256Sha256 "
                                                         "Sign&Encrypt, no unsecured endpoint")
    s.add_argument("--private-key", metavar="FILE", help="the server's private key (PEM), with --certificate")
    s.add_argument("--trust", metavar="FILE", action="append", default=[],
                   help="with --certificate: accept only clients presenting this certificate (repeatable)")
    s.add_argument("--user", metavar="NAME", help="admit only clients that give this user name and the password "
                                                  "of --password-file")
    s.add_argument("--password-file", metavar="FILE", help="with --user: the file whose first line is the "
                                                           "password (readable by its owner only: chmod 600)")
    s.add_argument("--insecure", action="store_true",
                   help="serve a non-loopback address without security (a warning is printed)")
    options.add_json(s)
    s.set_defaults(func=run)


def port_number(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port number: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"must be 0..65535, not {value}")
    return value


LOOPBACK = ("127.0.0.1", "localhost", "::1")


def security_of(args: argparse.Namespace) -> Any:
    """The server's Security (None: unsecured), after the loopback rule."""
    from recall.sim.opcua.server import Security
    if bool(args.certificate) != bool(args.private_key):
        raise UsageError("--certificate and --private-key go together")
    if args.trust and not args.certificate:
        raise UsageError("--trust needs --certificate and --private-key (the clients' certificates are checked "
                         "on a secured channel)")
    off_loopback = args.host not in LOOPBACK
    if args.certificate:
        for option, path in (("--certificate", args.certificate), ("--private-key", args.private_key),
                             *(("--trust", t) for t in args.trust)):
            if not Path(path).is_file():
                raise UsageError(f"{option} {path}: no such file")
        if off_loopback and not (args.trust or args.user) and not args.insecure:
            raise UsageError(f"refusing to serve {args.host} to any client: give --trust CLIENT-CERTIFICATE or "
                             f"--user NAME --password-file FILE, or --insecure")
        return Security(Path(args.certificate), Path(args.private_key), [Path(t) for t in args.trust])
    if off_loopback:
        if not args.insecure:
            raise UsageError(f"refusing to serve {args.host} without security: give --certificate and "
                             f"--private-key (Basic256Sha256 Sign&Encrypt) with --trust or --user, or --insecure")
        print(f"recall cell serve: warning: serving {args.host} WITHOUT security (--insecure): anyone who can "
              f"reach it can drive the cell" + (" and read the password as it crosses the network" if args.user
                                                 else ""), file=sys.stderr)
    return None


def credentials_of(args: argparse.Namespace) -> Any:
    """The user and password clients must give (None: none asked)."""
    from recall.sim.opcua.auth import CredentialError, Credentials, check_user, read_password_file
    if bool(args.user) != bool(args.password_file):
        raise UsageError("--user and --password-file go together (the password is read from the file, never "
                         "given on the command line)")
    if not args.user:
        return None
    try:
        return Credentials(check_user(args.user, "--user"), read_password_file(args.password_file,
                                                                               "--password-file"))
    except CredentialError as e:
        raise UsageError(str(e)) from None


def authentication(security: Any, credentials: Any) -> str:
    """How the clients are told apart, as --json and the first line say it."""
    ways = (["user/password"] if credentials else []) + (["certificate"] if security and security.trusted else [])
    return " and ".join(ways) or "none"


def run(args: argparse.Namespace) -> int:
    from recall.sim.opcua.errors import CellUnavailable, require_asyncua

    from .cell_wiring import CellWiring
    try:
        require_asyncua()
        security = security_of(args)
        credentials = credentials_of(args)
        wiring = CellWiring(args.kb)
        problem = wiring.problem(args.problem)
        wiring.cell(wiring.faults(args.fault, problem), args.seed)          # checked before serving
    except (UsageError, CellUnavailable) as e:
        print(f"recall cell serve: {e}", file=sys.stderr)
        return exitcodes.USAGE
    return serve(wiring, problem, args, security, credentials)


def cell_factory(wiring: Any, problem: str) -> Any:
    """(fault specs, seed) -> a fresh cell: the server's, at each Reset.
    A campaign's Configure may name objects its plans create, which the
    client has checked against the plan: here only the specs themselves."""
    from recall.sim.faults import FaultSpecError, parse_faults

    def make(specs: list[str], seed: int) -> Any:
        try:
            named = {f.target for f in parse_faults(specs) if f.target}
            return wiring.cell(wiring.faults(specs, problem, named), seed)
        except (UsageError, FaultSpecError) as e:
            raise ValueError(str(e)) from None
    return make


def serve(wiring: Any, problem: str, args: argparse.Namespace, security: Any, credentials: Any = None) -> int:
    from recall.sim.opcua.link import LoopThread
    from recall.sim.opcua.server import CellServer
    server = CellServer(cell_factory(wiring, problem), args.fault, args.seed, host=args.host, port=args.port,
                        security=security, credentials=credentials)
    thread = LoopThread("recall-cell-server")
    try:
        try:
            thread.run(server.start(), 120)
        except OSError as e:
            print(f"recall cell serve: cannot listen on {args.host} port {args.port}: "
                  f"{e.strerror or e}", file=sys.stderr)
            return exitcodes.USAGE
        except Exception as e:         # a certificate or key asyncua cannot load
            print(f"recall cell serve: cannot start the server: {type(e).__name__}: {e}", file=sys.stderr)
            return exitcodes.USAGE
        # the address space (half a million objects: the standard nodes) lives
        # as long as the server: frozen, a full collection set off by the
        # physics of an Execute no longer walks it (50-100 ms each, a few a product)
        from recall.lang.memory import settle_heap
        settle_heap()
        policy = "Basic256Sha256 Sign&Encrypt" if security else "none"
        auth = authentication(security, credentials)
        try:                            # (a signal that comes as the line is printed stops the server too)
            if args.json:
                print(json.dumps({"url": server.url, "problem": problem, "security": policy,
                                  "authentication": auth, "faults": len(args.fault), "seed": args.seed}),
                      flush=True)
            else:
                print(f"recall cell serve: serving the {problem} cell at {server.url} (security: {policy}; "
                      f"authentication: {auth}; {len(args.fault)} fault{'s' * (len(args.fault) != 1)}, seed "
                      f"{args.seed}); Ctrl-C stops", flush=True)
            threading.Event().wait()
        except KeyboardInterrupt:       # Ctrl-C or SIGTERM: the way a server is stopped
            print("recall cell serve: stopped", file=sys.stderr)
        return exitcodes.OK
    finally:
        try:
            thread.run(server.stop(), 10)
        except Exception:               # stopping a server that did not start, or is gone already
            pass
        thread.close()
