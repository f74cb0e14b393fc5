"""Run `recall ARGS` in a forked child of the test process: the modules are
imported once, yet each run has its own process, so a crash signal, a hang
(killed at the timeout) or an exception that escapes `cli.main` is seen as
such and cannot take the test session down with it."""
from __future__ import annotations

import faulthandler
import io
import logging
import os
import signal
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass

from recall.repl import exitcodes

ESCAPED = 99            # the child's code when an exception escaped main()
KNOWN_CODES = {code for code, _ in exitcodes.TABLE}


@dataclass
class Outcome:
    argv: list[str]
    rc: int | None              # exit code, None when killed
    signal: int | None          # the signal that ended it
    timed_out: bool
    out: str
    err: str

    def problems(self, halts: bool = False) -> list[str]:
        """What makes this run a failure: a traceback, a hang, a crash, an unknown
        code -- unless `halts`: the input calls halt/1, whose status (any byte,
        halt(-1) is 255 as in SWI) is the exit code that run, query and repl document."""
        found = []
        if self.timed_out:
            found.append("hang (killed at the timeout)")
        elif self.signal is not None:
            found.append(f"killed by signal {signal.Signals(self.signal).name}")
        elif self.rc == ESCAPED:
            found.append("an exception escaped cli.main")
        elif self.rc not in KNOWN_CODES and not halts:
            found.append(f"exit code {self.rc} is not in repl/exitcodes.py")
        if "Traceback (most recent call last)" in self.err:
            found.append("a traceback on stderr")
        if self.rc == exitcodes.INTERNAL or "internal error" in self.err:
            found.append("an internal error")
        return found

    def describe(self) -> str:
        return (f"recall {' '.join(map(repr, self.argv))}: {', '.join(self.problems())}; rc={self.rc}\n"
                f"--- stderr (last 1500 chars):\n{self.err[-1500:]}")


@dataclass
class Case:
    """One run: the arguments, standard input (None: closed), and whether
    standard output is a pipe whose reader has already gone."""
    argv: list[str]
    stdin: bytes | None = b""
    closed_pipe: bool = False
    env: dict[str, str] | None = None
    cwd: str | None = None
    timeout: float = 30.0


def run_cli(argv: list[str], stdin: bytes | None = b"", timeout: float = 30.0,
            env: dict[str, str] | None = None, cwd: str | None = None, closed_pipe: bool = False) -> Outcome:
    """`recall *argv` with `stdin` (None: closed) in a forked child."""
    return run_all([Case(list(argv), stdin, closed_pipe, env, cwd, timeout)], jobs=1)[0]


def run_all(cases: list[Case], jobs: int = 2) -> list[Outcome]:
    """Run the cases, `jobs` children at a time; outcomes in the cases' order."""
    with tempfile.TemporaryDirectory(prefix="recall-fork-") as tmp:
        outcomes: list[Outcome | None] = [None] * len(cases)
        running: dict[int, tuple[int, dict[str, str], float]] = {}     # pid -> (index, paths, deadline)
        pending = list(enumerate(cases))
        while pending or running:
            while pending and len(running) < jobs:
                index, case = pending.pop(0)
                paths = {name: os.path.join(tmp, f"{index}.{name}") for name in ("in", "out", "err")}
                with open(paths["in"], "wb") as f:
                    f.write(case.stdin or b"")
                pid = os.fork()
                if pid == 0:                                # the child: never returns
                    _child(case, paths)
                running[pid] = (index, paths, time.monotonic() + case.timeout)
            for pid, (index, paths, deadline) in list(running.items()):
                status = _poll(pid, deadline)
                if status is None:
                    continue
                del running[pid]
                rc, sig, timed_out = status
                outcomes[index] = Outcome(list(cases[index].argv), rc, sig, timed_out,
                                          _read(paths["out"]), _read(paths["err"]))
            time.sleep(0.01)
    return [o for o in outcomes if o is not None]


def _read(path: str) -> str:
    with open(path, encoding="utf-8", errors="replace") as f:
        return f.read()


def _poll(pid: int, deadline: float) -> tuple[int | None, int | None, bool] | None:
    """The child's end (code, signal, timed out), or None while it runs."""
    done, status = os.waitpid(pid, os.WNOHANG)
    if done:
        if os.WIFSIGNALED(status):
            return None, os.WTERMSIG(status), False
        return os.WEXITSTATUS(status), None, False
    if time.monotonic() > deadline:
        os.killpg(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        return None, None, True
    return None


def _child(case: Case, paths: dict[str, str]) -> None:
    rc = ESCAPED
    argv, close_stdin, env, cwd = case.argv, case.stdin is None, case.env, case.cwd
    try:
        os.setpgid(0, 0)
        faulthandler.disable()          # the test session's handler writes to the session's terminal
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGALRM):
            signal.signal(sig, signal.SIG_DFL)
        if close_stdin:
            os.close(0)
        else:
            fd = os.open(paths["in"], os.O_RDONLY)
            os.dup2(fd, 0)
            os.close(fd)
        for fd, name in ((1, "out"), (2, "err")):
            target = os.open(paths[name], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            os.dup2(target, fd)
            os.close(target)
        if case.closed_pipe:                # as `recall ... | true`: the reader is gone
            read_end, write_end = os.pipe()
            os.close(read_end)
            os.dup2(write_end, 1)
            os.close(write_end)
        # Fresh standard streams, as the interpreter makes them at start-up.
        sys.stdin = None if close_stdin else io.TextIOWrapper(io.FileIO(0, "r", closefd=False), encoding="utf-8")
        sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), encoding="utf-8", line_buffering=False)
        sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), encoding="utf-8",
                                      errors="backslashreplace", line_buffering=True)
        logging.root.handlers.clear()
        if env:
            os.environ.update(env)
        if cwd:
            os.chdir(cwd)
        from recall.repl.cli import main
        try:
            rc = main(list(argv))
        except SystemExit as e:                             # argparse: --help, usage errors
            rc = e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
        except BaseException:
            traceback.print_exc()
            rc = ESCAPED
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except Exception:
                pass
    except BaseException:
        try:
            traceback.print_exc()
        except Exception:
            pass
    finally:
        os._exit(rc if isinstance(rc, int) and 0 <= rc < 256 else ESCAPED)
