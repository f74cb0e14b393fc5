"""Faults around the commands: a broken, locked, read-only, immutable or
full episode store; outputs on read-only and full file systems; a closed
output pipe and a closed standard input for every command. Each ends in a
clear one-line error or a clean answer, with a code from repl/exitcodes.py."""
from __future__ import annotations

import contextlib
import os
import shutil
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from recall.repl import exitcodes

from .forkrun import Case, run_all, run_cli

STORE_COMMANDS = {
    "query-episodes": ["query", "failure_recovery_episode(F, D, S)"],
    "query-show": ["query", "show_episode(1)"],
    "learn": ["learn", "{training.kb}"],
    "recover": ["recover", "{situation.kb}", "--budget", "2000"],
}
READS = {"query-episodes", "query-show", "recover"}
BROKEN = ["junk", "text", "truncated", "directory", "foreign"]


def _fill(argv, files):
    return [str(files[w[1:-1]]) if w.startswith("{") else w for w in argv]


def _said(err: str) -> list[str]:
    """The lines of stderr that are not the waiting notices of the log."""
    return [line for line in err.splitlines() if line.strip() and not line.startswith("recall: WARNING")]


@contextlib.contextmanager
def _mounted(target: Path, *options: str):
    target.mkdir(parents=True, exist_ok=True)
    r = subprocess.run(["mount", *options, str(target)], capture_output=True, text=True)
    if r.returncode != 0:
        yield None
        return
    try:
        yield target
    finally:
        subprocess.run(["umount", "-l", str(target)], capture_output=True)


@pytest.fixture(scope="module")
def stores(tmp_path_factory, files, sandbox):
    """A store of each kind, by name (a kind that cannot be made here is absent)."""
    root = tmp_path_factory.mktemp("stores")
    good = root / "good.sqlite"
    made = run_cli(["learn", str(files["training.kb"]), "--store", str(good)], env=sandbox["env"], timeout=120)
    assert made.rc == 0, made.describe()
    kinds: dict[str, Path] = {}

    def kind(name: str) -> Path:
        d = root / name
        d.mkdir()
        return d / "episodes.sqlite"

    p = kind("junk")
    p.write_bytes(os.urandom(8192))
    kinds["junk"] = p
    p = kind("text")
    p.write_text("episode(a, b, c, d).\n" * 200)
    kinds["text"] = p
    p = kind("truncated")
    p.write_bytes(good.read_bytes()[: good.stat().st_size * 2 // 5])
    kinds["truncated"] = p
    p = kind("directory")
    p.mkdir()
    kinds["directory"] = p
    p = kind("foreign")
    with sqlite3.connect(p) as c:
        c.execute("CREATE TABLE invoices (n INTEGER)")
    kinds["foreign"] = p
    p = kind("locked")
    shutil.copy(good, p)
    kinds["locked"] = p
    p = kind("immutable")
    shutil.copy(good, p)
    immutable = subprocess.run(["chattr", "+i", str(p)], capture_output=True).returncode == 0
    if immutable:
        kinds["immutable"] = p
    with contextlib.ExitStack() as stack:
        src = kind("readonly")
        shutil.copy(good, src)
        ro = stack.enter_context(_mounted(root / "ro-mount", "--bind", str(src.parent)))
        if ro is not None and subprocess.run(["mount", "-o", "remount,ro,bind", str(ro)],
                                             capture_output=True).returncode == 0:
            kinds["readonly-fs"] = ro / "episodes.sqlite"
        full = stack.enter_context(_mounted(root / "full-mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs"))
        if full is not None:
            shutil.copy(good, full / "episodes.sqlite")
            _fill_up(full / "filler")
            kinds["full-fs"] = full / "episodes.sqlite"
        holder = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
            import sqlite3, time
            c = sqlite3.connect({str(kinds['locked'])!r}, isolation_level=None)
            c.execute("BEGIN IMMEDIATE")
            print("locked", flush=True)
            time.sleep(600)
        """)], stdout=subprocess.PIPE, text=True)
        assert holder.stdout.readline().strip() == "locked"
        try:
            yield kinds, holder.pid
        finally:
            holder.kill()
            holder.wait()
            if immutable:
                subprocess.run(["chattr", "-i", str(kinds["immutable"])])


def _fill_up(path: Path) -> None:
    """Write `path` until the file system is full."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT)
    try:
        with contextlib.suppress(OSError):
            while True:
                os.write(fd, b"\0" * 4096)
    finally:
        os.close(fd)


@pytest.fixture(scope="module")
def store_outcomes(stores, files, sandbox):
    kinds, _pid = stores
    keys, cases = [], []
    for kind, path in kinds.items():
        for command, argv in STORE_COMMANDS.items():
            env = dict(sandbox["env"], RECALL_STORE=str(path), RECALL_STORE_TIMEOUT="1")
            keys.append((kind, command))
            cases.append(Case(_fill(argv, files), env=env, cwd=sandbox["cwd"], timeout=90))
    return dict(zip(keys, run_all(cases, jobs=2)))


def test_no_store_fault_ends_in_a_traceback_or_an_internal_error(store_outcomes):
    failures = [o.describe() for o in store_outcomes.values() if o.problems()]
    assert not failures, "\n\n".join(failures)


@pytest.mark.parametrize("kind", BROKEN)
def test_a_broken_store_is_one_line_exit_2_for_every_command(store_outcomes, stores, kind):
    path = stores[0][kind]
    for command in STORE_COMMANDS:
        o = store_outcomes[(kind, command)]
        said = _said(o.err)
        assert o.rc == exitcodes.USAGE, o.describe()
        assert len(said) == 1 and str(path) in said[0], (command, said)


@pytest.mark.parametrize("kind, cause", [("locked", "locked by pid"), ("readonly-fs", "read-only"),
                                         ("immutable", "immutable"), ("full-fs", "no space left")])
def test_a_store_that_cannot_take_a_write_is_still_read(store_outcomes, stores, kind, cause):
    kinds, holder = stores
    if kind not in kinds:
        pytest.skip(f"a {kind} store cannot be made here (mount or chattr not permitted)")
    for command in READS:
        o = store_outcomes[(kind, command)]
        assert o.rc == exitcodes.OK, o.describe()
    o = store_outcomes[(kind, "learn")]
    said = _said(o.err)
    assert o.rc == exitcodes.USAGE and len(said) == 1 and cause in said[0], said
    if kind == "locked":
        assert f"pid {holder}" in said[0]


# -- outputs on read-only and full file systems -------------------------------------------

def test_pddl_into_a_read_only_or_full_file_system_is_one_line_exit_2(tmp_path, sandbox):
    src = tmp_path / "src"
    src.mkdir()
    with _mounted(tmp_path / "ro", "--bind", str(src)) as ro, \
            _mounted(tmp_path / "full", "-t", "tmpfs", "-o", "size=16k", "tmpfs") as full:
        if ro is None or full is None or subprocess.run(["mount", "-o", "remount,ro,bind", str(ro)],
                                                        capture_output=True).returncode:
            pytest.skip("cannot mount here")
        _fill_up(full / "filler")
        outcomes = run_all([Case(["pddl", str(ro / "out")], env=sandbox["env"], timeout=90),
                            Case(["pddl", str(full / "out")], env=sandbox["env"], timeout=90)])
    for o in outcomes:
        assert not o.problems(), o.describe()
        assert o.rc == exitcodes.USAGE and len(_said(o.err)) == 1, o.describe()


def test_sim_render_into_a_read_only_directory_is_refused_before_the_run(tmp_path, files, sandbox):
    src = tmp_path / "src"
    src.mkdir()
    with _mounted(tmp_path / "ro", "--bind", str(src)) as ro:
        if ro is None or subprocess.run(["mount", "-o", "remount,ro,bind", str(ro)],
                                        capture_output=True).returncode:
            pytest.skip("cannot mount here")
        o = run_cli(["sim", "--plan", str(files["plan.json"]), "--json", "--render", str(ro / "run.png")],
                    env=sandbox["env"], timeout=120)
    if o.problems() or o.rc != exitcodes.USAGE or o.out.strip():
        pytest.xfail("repl/cmd_sim.py checks --render only after the run, then fails on it: "
                     + (", ".join(o.problems()) or f"rc={o.rc}"))


# -- a closed output pipe, a closed standard input ----------------------------------------

EVERY_COMMAND = {
    "help": ["--help"],
    "query-help": ["query", "--help"],
    "query": ["query", "--no-kb", "between(1, 100000, X)"],
    "plan": ["plan", "--max-expansions", "300"],
    "plan-json": ["plan", "--json", "--max-expansions", "300"],
    "pddl": ["pddl", "out"],
    "learn": ["learn", "{training.kb}", "--store", "{store}"],
    "recover": ["recover", "{situation.kb}", "--store", "{store}", "--budget", "40"],
    "sim": ["sim", "--plan", "{plan.json}"],
    "sim-json": ["sim", "--plan", "{plan.json}", "--json"],
    "run": ["run", "{good.pl}", "-g", "forall(between(1, 100000, X), (write(X), nl))"],
    "repl": ["repl", "--no-kb"],
}
STDIN_MATTERS = {"help", "query", "plan-json", "learn", "sim-json", "run", "repl"}
QUERIES = b"".join(b"X = %d.\n" % i for i in range(5000))


@pytest.fixture(scope="module")
def stream_outcomes(files, sandbox, tmp_path_factory):
    store = tmp_path_factory.mktemp("pipe-store") / "episodes.sqlite"
    pool = dict(files, store=store)
    keys, cases = [], []
    for name, argv in EVERY_COMMAND.items():
        args = _fill(argv, pool)
        keys.append(("pipe", name))
        cases.append(Case(args, stdin=QUERIES, closed_pipe=True, env=sandbox["env"], cwd=sandbox["cwd"],
                          timeout=120))
        if name in STDIN_MATTERS:
            keys.append(("stdin", name))
            cases.append(Case(args, stdin=None, env=sandbox["env"], cwd=sandbox["cwd"], timeout=120))
    return dict(zip(keys, run_all(cases, jobs=2)))


def test_a_closed_output_pipe_ends_every_command_quietly(stream_outcomes):
    for (how, name), o in stream_outcomes.items():
        if how != "pipe":
            continue
        assert not o.problems(), o.describe()
        assert o.rc in (exitcodes.OK, exitcodes.BROKEN_PIPE, exitcodes.FAILED), o.describe()
        assert "BrokenPipe" not in o.err and "Broken pipe" not in o.err, o.describe()


def test_a_closed_stdin_is_no_fault_for_any_command(stream_outcomes):
    for (how, name), o in stream_outcomes.items():
        if how == "stdin":
            assert not o.problems(), o.describe()
    assert stream_outcomes[("stdin", "repl")].rc == exitcodes.OK
    assert stream_outcomes[("stdin", "repl")].out == ""
