"""`recall cell serve` and `--cell` (issue 25), as a user runs them: a
supervised product over OPC UA gives the in-process report, a campaign the
same learning curve; a killed or frozen server is exit 7 ("cell lost")
naming the task operation, with the store intact; bad input is exit 2 with
a message and no traceback."""
from __future__ import annotations

import json
import os
import re
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("asyncua")

CELL_LOST = 7
FAULTS = ["--fault", "defective:peg_o3@self", "--fault", "collision:op=12"]
TIMES = ("wall_seconds", "physics_seconds", "recovery_seconds", "planning_seconds", "supervisor_overhead",
         "recovery_seconds_by", "planning_seconds_by", "store")


def recall(*args: str, timeout: float = 600) -> subprocess.CompletedProcess:
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.run([sys.executable, "-m", "recall", *args], capture_output=True, text=True, env=env,
                          timeout=timeout)


class Serve:
    """`recall cell serve --port 0 ARGS` in a subprocess; `url` from its first line."""

    def __init__(self, *args: str) -> None:
        self.p = subprocess.Popen([sys.executable, "-m", "recall", "cell", "serve", "--port", "0", *args],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.p.stdout.readline()
        assert "serving" in line, line + self.p.stderr.read()
        self.url = line.split(" at ", 1)[1].split()[0]

    def stop(self) -> tuple[int, str]:
        if self.p.stderr.closed:
            return self.p.returncode, ""
        if self.p.poll() is None:
            self.p.send_signal(signal.SIGINT)
        try:
            self.p.wait(20)
        except subprocess.TimeoutExpired:
            self.p.kill()
            self.p.wait()
        err = self.p.stderr.read()
        self.p.stdout.close()
        self.p.stderr.close()
        return self.p.returncode, err


@pytest.fixture
def serve():
    started: list[Serve] = []

    def start(*args: str) -> Serve:
        started.append(Serve(*args))
        return started[-1]
    yield start
    for s in started:
        if s.p.poll() is None:
            os.kill(s.p.pid, signal.SIGCONT)
        s.stop()


def timeless(d):
    if isinstance(d, dict):
        return {k: timeless(v) for k, v in d.items() if k not in TIMES}
    if isinstance(d, list):
        return [timeless(x) for x in d]
    return d


def episodes(store: Path) -> list[tuple]:
    """The stored episodes, their variables numbered by first appearance."""
    def canonical(term: str) -> str:
        names: dict[str, str] = {}
        return re.sub(r"\b_\d+", lambda m: names.setdefault(m.group(0), f"_V{len(names)}"), term)
    with sqlite3.connect(store) as c:
        rows = c.execute("SELECT fop_name, fdg_name, term FROM episodes ORDER BY id").fetchall()
    return [(f, d, canonical(t)) for f, d, t in rows]


def test_a_supervised_product_over_opcua_gives_the_in_process_report(serve, tmp_path):
    s = serve("--seed", "2", *FAULTS)
    common = ("supervise", "--seed", "2", "--operator", "planner", "--json")
    here = recall(*common, *FAULTS, "--store", str(tmp_path / "a.sqlite"))
    there = recall(*common, "--cell", s.url, "--store", str(tmp_path / "b.sqlite"))
    assert here.returncode == there.returncode == 0, there.stderr
    a, b = json.loads(here.stdout), json.loads(there.stdout)
    assert len(a["failures"]) == 2 and all(f["truth"] for f in a["failures"])   # the faults acted and were scored
    assert timeless(a) == timeless(b)
    assert episodes(tmp_path / "a.sqlite") == episodes(tmp_path / "b.sqlite") != []
    again = recall(*common, "--cell", s.url, "--store", str(tmp_path / "c.sqlite"))   # Reset: the same cell again
    assert timeless(json.loads(again.stdout)) == timeless(a)
    code, err = s.stop()
    assert code == 0 and "Traceback" not in err


def test_a_campaign_over_opcua_has_the_in_process_learning_curve(serve):
    s = serve()
    common = ("campaign", "--products", "3", "--seed", "4", "--json")
    here, there = recall(*common), recall(*common, "--cell", s.url)
    assert here.returncode == there.returncode == 0, there.stderr
    a, b = json.loads(here.stdout), json.loads(there.stdout)
    assert b["crashes"] == 0 and b["completed"] == 3
    assert timeless(a) == timeless(b)


def wait_for_task(url: str, at_least: int, timeout: float = 60) -> None:
    """Until the served cell's TaskIndex reaches `at_least` (a third party watching)."""
    from asyncua import ua
    from asyncua.sync import Client
    with Client(url) as c:
        idx = c.get_namespace_index("urn:recall:cell")
        node = c.get_node(ua.NodeId("Cell.TaskIndex", idx))
        end = time.monotonic() + timeout
        while node.read_value() < at_least:
            assert time.monotonic() < end, "the supervisor never got there"
            time.sleep(0.01)


@pytest.mark.parametrize("how", ["kill", "freeze"])
def test_a_server_killed_or_frozen_mid_product_is_cell_lost(serve, tmp_path, how):
    s = serve("--seed", "2", *FAULTS)
    store = tmp_path / "store.sqlite"
    sup = subprocess.Popen([sys.executable, "-m", "recall", "supervise", "--seed", "2", "--operator", "planner",
                            "--json", "--cell", s.url, "--cell-timeout", "1", "--store", str(store)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_task(s.url, 20)
    t0 = time.monotonic()
    os.kill(s.p.pid, signal.SIGKILL if how == "kill" else signal.SIGSTOP)
    out, err = sup.communicate(timeout=60)
    assert time.monotonic() - t0 < 8
    assert sup.returncode == CELL_LOST, err
    assert "Traceback" not in err and "cell lost: " + s.url in err
    assert ("no answer within 1 s" if how == "freeze" else "the link failed") in err
    report = json.loads(out)
    assert report["completed"] is False and report["cell_lost"]["task_index"] >= 20
    assert report["cell_lost"]["task_operation"] in err
    with sqlite3.connect(store) as c:
        assert c.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    # only complete episodes: each learned one is a whole episode/4 term
    assert all(term.startswith("episode(") for _, _, term in episodes(store))


# -- a fleet of remote cells (issue 26: recall fleet --cell URL, repeated) -------------------------

FLEET = ("fleet", "--products", "4", "--seed", "1", "--json")
SAME = ("completed", "no_recovery", "crashes", "failures", "families", "products")


def test_a_fleet_of_remote_cells_runs_the_products_of_the_fleet_in_process(serve, tmp_path):
    a, b = serve(), serve()
    there = recall(*FLEET, "--cell", a.url, "--cell", b.url, "--store", str(tmp_path / "remote.sqlite"))
    here = recall(*FLEET, "--cells", "2", "--store", str(tmp_path / "here.sqlite"))
    assert there.returncode == here.returncode == 0, there.stderr
    remote, local = json.loads(there.stdout), json.loads(here.stdout)
    assert remote["cells"] == 2 and {k: remote[k] for k in SAME} == {k: local[k] for k in SAME}
    assert remote["completed"] == 4 and len(episodes(tmp_path / "remote.sqlite")) == remote["episodes_stored"] > 0


def test_a_remote_cell_of_a_fleet_lost_stops_that_cell_only_exit_7(serve, tmp_path):
    a, b = serve(), serve()
    store = tmp_path / "store.sqlite"
    fleet = subprocess.Popen([sys.executable, "-m", "recall", *FLEET[:2], "6", *FLEET[3:], "--cell", a.url,
                              "--cell", b.url, "--cell-timeout", "1", "--store", str(store)],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_task(b.url, 20)
    os.kill(b.p.pid, signal.SIGKILL)
    out, err = fleet.communicate(timeout=300)
    assert fleet.returncode == CELL_LOST, err
    assert "Traceback" not in err and "cell 2 stopped: cell lost: " + b.url in err and "during task operation" in err
    report = json.loads(out)
    assert report["completed"] == 3 and report["crashes"] == 0      # cell 1 ran its three products on
    with sqlite3.connect(store) as c:
        assert c.execute("PRAGMA integrity_check").fetchone() == ("ok",)


@pytest.mark.parametrize("args, says", [
    (["--cells", "3", "--cell", "opc.tcp://127.0.0.1:1"], "--cells 3 with 1 --cell URL(s)"),
    (["--cell", "opc.tcp://127.0.0.1:1", "--cell", "opc.tcp://127.0.0.1:1"], "each URL once"),
    (["--cell", "opc.tcp://127.0.0.1:1"], "cannot connect"),
    ([], "give --cells N"),
])
def test_bad_fleet_cells_are_exit_2(tmp_path, args, says):
    store = tmp_path / "store.sqlite"
    r = recall("fleet", "--products", "2", *args, "--store", str(store))
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr
    assert not store.exists()


def test_serve_json_names_the_url_first():
    p = subprocess.Popen([sys.executable, "-m", "recall", "cell", "serve", "--port", "0", "--json", "--seed", "3",
                          "--fault", "jam:feeder_sp"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        first = json.loads(p.stdout.readline())
    finally:
        p.send_signal(signal.SIGINT)
        p.communicate(timeout=20)
    assert first["url"].startswith("opc.tcp://127.0.0.1:") and first["security"] == "none"
    assert (first["problem"], first["faults"], first["seed"]) == ("cranfield", 1, 3) and p.returncode == 0


def test_serve_on_a_port_in_use_is_exit_2_naming_the_port():
    with socket.socket() as held:
        held.bind(("127.0.0.1", 0))
        held.listen()
        port = held.getsockname()[1]
        r = recall("cell", "serve", "--port", str(port), timeout=120)
    assert r.returncode == 2 and f"port {port}" in r.stderr and "Traceback" not in r.stderr


def test_serving_beyond_loopback_needs_security_or_insecure():
    r = recall("cell", "serve", "--host", "0.0.0.0", "--port", "0")
    assert r.returncode == 2 and "refusing to serve 0.0.0.0 without security" in r.stderr
    s = Serve("--host", "0.0.0.0", "--insecure")
    code, err = s.stop()
    assert code == 0 and "WITHOUT security (--insecure)" in err


@pytest.mark.parametrize("args, says", [
    (("--cell", "opc.tcp//nowhere"), "not an OPC UA URL"),
    (("--cell", "opc.tcp://127.0.0.1:1"), "cannot connect"),
    (("--cell", "opc.tcp://127.0.0.1:1", "--fault", "jam:feeder_sp"), "the faults are the cell's secret"),
    (("--cell", "opc.tcp://127.0.0.1:1", "--render", "x.gif"), "needs the in-process cell's frames"),
    (("--cell", "opc.tcp://127.0.0.1:1", "--cell-timeout", "0"), "must be above 0"),
])
def test_bad_cell_options_are_exit_2_with_a_message(args, says):
    r = recall("supervise", "--operator", "none", *args)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr


NO_ASYNCUA = "import sys; sys.modules['asyncua'] = None; from recall.repl.cli import main; sys.exit(main(sys.argv[1:]))"


@pytest.mark.parametrize("args", [("supervise", "--cell", "opc.tcp://127.0.0.1:4840"),
                                  ("sim", "--cell", "opc.tcp://127.0.0.1:4840"), ("cell", "serve")])
def test_without_asyncua_the_message_says_what_to_install(args):
    r = subprocess.run([sys.executable, "-c", NO_ASYNCUA, *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "pip install 'recall[opcua]'" in r.stderr and "Traceback" not in r.stderr


def test_the_in_process_commands_do_not_need_asyncua():
    r = subprocess.run([sys.executable, "-c", NO_ASYNCUA, "sim", "--json"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr


def test_a_server_that_is_not_a_recall_cell_is_exit_2():
    from asyncua.sync import Server
    s = Server()
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    s.set_endpoint(f"opc.tcp://127.0.0.1:{port}/")
    s.start()
    try:
        r = recall("sim", "--cell", f"opc.tcp://127.0.0.1:{port}")
    finally:
        s.stop()
    assert r.returncode == 2 and "not a recall cell" in r.stderr and "Traceback" not in r.stderr


def test_every_new_command_has_help():
    for args in (("cell", "--help"), ("cell", "serve", "--help")):
        r = recall(*args)
        assert r.returncode == 0 and "OPC UA" in r.stdout
    r = recall("cell", "serve", "--help")
    assert all(w in r.stdout for w in ("--host", "--port", "--certificate", "--private-key", "--insecure",
                                        "--trust", "exit codes:"))


# -- user/password authentication ----------------------------------------------------

SECRET = "s3cret horse"


def secret_file(tmp_path: Path, name: str = "pw", text: str = SECRET + "\n", mode: int = 0o600) -> Path:
    p = tmp_path / name
    p.write_text(text)
    p.chmod(mode)
    return p


def with_user(url: str, user: str) -> str:
    return url.replace("opc.tcp://", f"opc.tcp://{user}@")


def test_a_cell_with_a_user_admits_the_right_password_only(serve, tmp_path):
    s = serve("--user", "op", "--password-file", str(secret_file(tmp_path)))
    url = with_user(s.url, "op")
    good = recall("sim", "--json", "--cell", url, "--cell-password-file", str(secret_file(tmp_path, "mine")))
    assert good.returncode == 0, good.stderr
    env = dict(os.environ, NO_COLOR="1", RECALL_CELL_PASSWORD=SECRET)
    by_env = subprocess.run([sys.executable, "-m", "recall", "sim", "--json", "--cell", url], capture_output=True,
                            text=True, env=env, timeout=600)
    assert by_env.returncode == 0, by_env.stderr
    refused = {
        ("--cell", url, "--cell-password-file", str(secret_file(tmp_path, "bad", "wrong\n"))):
            "the cell refused user op: wrong user name or password",
        ("--cell", url): "no password for user op: give --cell-password-file FILE or set $RECALL_CELL_PASSWORD",
        ("--cell", s.url): "the cell requires a user name and password",
        ("--cell", s.url, "--cell-password-file", str(secret_file(tmp_path, "x"))): "the URL names no user",
    }
    for args, says in refused.items():
        r = recall("supervise", "--operator", "none", "--json", *args)
        assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, (args, r.stderr)
        assert SECRET not in r.stdout + r.stderr
    code, err = s.stop()
    assert code == 0 and SECRET not in err


def test_serve_says_how_clients_are_told_apart(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "recall", "cell", "serve", "--port", "0", "--json", "--user", "op",
                          "--password-file", str(secret_file(tmp_path))], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    try:
        first = p.stdout.readline()
    finally:
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=20)
    assert json.loads(first)["authentication"] == "user/password"
    assert SECRET not in first + out + err


@pytest.mark.parametrize("args, says", [
    (("--user", "op"), "--user and --password-file go together"),
    (("--password-file", "PW"), "--user and --password-file go together"),
    (("--user", "op", "--password-file", "OPEN"), "lets the group or others in; a password file must be the "
                                                  "owner's only (chmod 600"),
    (("--user", "op", "--password-file", "MISSING"), "no such file"),
    (("--user", "o p", "--password-file", "PW"), "--user 'o p': a user name is 1 to 64 letters"),
    (("--host", "0.0.0.0", "--certificate", "CERT", "--private-key", "CERT"),
     "refusing to serve 0.0.0.0 to any client: give --trust CLIENT-CERTIFICATE or --user NAME --password-file"),
])
def test_bad_credentials_for_serve_are_exit_2(tmp_path, args, says):
    files = {"PW": secret_file(tmp_path), "OPEN": secret_file(tmp_path, "open", mode=0o644),
             "MISSING": tmp_path / "missing", "CERT": secret_file(tmp_path, "cert", "not read\n")}
    r = recall("cell", "serve", "--port", "0", *(str(files.get(a, a)) for a in args), timeout=120)
    assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert SECRET not in r.stderr


def test_a_password_in_the_url_is_refused_and_not_shown():
    r = recall("sim", "--cell", f"opc.tcp://op:{SECRET}@127.0.0.1:4840")
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "opc.tcp://op:***@127.0.0.1:4840: a password does not go in the URL" in r.stderr
    assert SECRET not in r.stdout + r.stderr


def test_the_debug_log_does_not_show_the_password(serve, tmp_path):
    s = serve("--user", "op", "--password-file", str(secret_file(tmp_path)))
    r = recall("-vv", "sim", "--json", "--cell", with_user(s.url, "op"), "--cell-password-file",
               str(secret_file(tmp_path, "mine")))
    assert r.returncode == 0, r.stderr[-2000:]
    assert "ActivateSessionRequest" in r.stderr            # asyncua's log is there, the password is not
    assert SECRET not in r.stdout + r.stderr
