"""A throw-away PostgreSQL server for the tests of the server episode store.

RECALL_TEST_PG names a server the tests may use (a superuser's URL, as
.ci/run exports it); without it, and with PostgreSQL's server binaries on
this machine, one cluster is made for the test session in a temporary
directory (initdb, as an unprivileged user when the tests run as root:
PostgreSQL refuses root), listening on a free port of 127.0.0.1 with
password authentication, and stopped at the end. The tests skip only when
neither is there: no server binary at all.

Each test gets a database of its own (`fresh_database`).
"""
from __future__ import annotations

import atexit
import glob
import os
import shutil
import socket
import subprocess
import tempfile
import uuid
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

USER, PASSWORD = "recall", "pw-" + uuid.uuid4().hex[:12]


def binaries() -> Path | None:
    """The directory of initdb and pg_ctl, or None."""
    found = shutil.which("initdb")
    if found and shutil.which("pg_ctl"):
        return Path(found).resolve().parent
    for d in sorted(glob.glob("/usr/lib/postgresql/*/bin"), reverse=True):
        if (Path(d) / "initdb").exists() and (Path(d) / "pg_ctl").exists():
            return Path(d)
    return None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Cluster:
    """A cluster of our own: start() gives its superuser URL, stop() ends it."""

    def __init__(self, bindir: Path) -> None:
        self.bindir = bindir
        self.dir = Path(tempfile.mkdtemp(prefix="recall-test-pg-"))
        self.data = self.dir / "data"
        self.port = _free_port()
        self.as_user: list[str] = []
        if os.geteuid() == 0:       # initdb and postgres refuse to run as root
            self.as_user = ["runuser", "-u", "nobody", "--"]

    def _run(self, *cmd: str) -> None:
        subprocess.run([*self.as_user, *cmd], check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                       timeout=120)

    def start(self) -> str:
        pwfile = self.dir / "pw"
        pwfile.write_text(PASSWORD + "\n")
        os.chmod(self.dir, 0o755)
        if self.as_user:
            shutil.chown(self.dir, "nobody")
            shutil.chown(pwfile, "nobody")
        self._run(str(self.bindir / "initdb"), "-D", str(self.data), "-U", USER, "-A", "scram-sha-256",
                  f"--pwfile={pwfile}", "--no-sync")
        self.pg_ctl("start", "-w", "-l", str(self.dir / "log"))
        return f"postgresql://{USER}:{PASSWORD}@127.0.0.1:{self.port}/postgres"

    def pg_ctl(self, *args: str) -> None:
        opts = f"-p {self.port} -k {self.dir} -c listen_addresses=127.0.0.1 -c fsync=off"
        self._run(str(self.bindir / "pg_ctl"), "-D", str(self.data), "-o", opts, *args)

    def restart(self) -> None:
        self.pg_ctl("restart", "-w", "-m", "fast", "-l", str(self.dir / "log"))

    def stop(self) -> None:
        try:
            self.pg_ctl("stop", "-m", "immediate", "-w")
        except (subprocess.SubprocessError, OSError):
            pass
        shutil.rmtree(self.dir, ignore_errors=True)


def with_database(url: str, name: str) -> str:
    parts = urlsplit(url)
    return urlunsplit(parts._replace(path="/" + name))


def fresh_database(admin_url: str) -> str:
    """A new empty database on the server; its URL (the admin's credentials)."""
    import psycopg
    name = "t_" + uuid.uuid4().hex[:16]
    with psycopg.connect(admin_url, autocommit=True) as conn:
        conn.execute(f'CREATE DATABASE "{name}"')
    return with_database(admin_url, name)


def without_password(url: str) -> tuple[str, str]:
    """(the URL with no password, the password): for PGPASSWORD and PGPASSFILE."""
    parts = urlsplit(url)
    host = parts.hostname + (f":{parts.port}" if parts.port else "")
    return urlunsplit(parts._replace(netloc=f"{parts.username}@{host}")), parts.password or ""


_STARTED: dict[str, object] = {}


def admin_url() -> str | None:
    """RECALL_TEST_PG, else the URL of this session's own cluster (started
    at the first call, stopped at exit); None when no server binary exists."""
    env = os.environ.get("RECALL_TEST_PG")
    if env:
        return env
    if "url" not in _STARTED:
        bindir = binaries()
        if bindir is None:
            return None
        cluster = Cluster(bindir)
        atexit.register(cluster.stop)
        _STARTED["url"] = cluster.start()
    return str(_STARTED["url"])


def pg_url_or_skip() -> str:
    """A fresh database's URL; the test skips only when no server binary exists."""
    import pytest
    admin = admin_url()
    if admin is None:
        pytest.skip("no PostgreSQL server binary (initdb, pg_ctl) on this machine")
    return fresh_database(admin)
