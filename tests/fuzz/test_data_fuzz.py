"""Data is never code, caches are never trusted (issue 28), fuzzed.

* Random situation files -- valid facts, directives, rules, garbage bytes,
  truncated terms, huge atoms, deep nesting, in any mix -- given to `recall
  learn` and `recall recover`: an exit code of repl/exitcodes.py, never a
  traceback; nothing created outside the run's own directory (a directive
  that would plant a file never runs); a file with a directive that stands
  as a clause of its own is refused with exit 2.
* Random cache directories -- RECALL_CACHE_DIR naming a file, a FIFO, a path
  under a file, a directory of any mode, a real cache whose files are
  truncated, garbage, flipped, symlinked to a file outside, FIFOs,
  directories, of any mode, plus garbage under valid-looking names: `recall
  query true` succeeds with the output it has without a cache, and no file
  outside the cache directory changes. These runs are separate interpreters
  (not forked from the test process, whose parser and keys are already in
  memory): each reads the cache from disk as a user's run does.
"""
from __future__ import annotations

import hashlib
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from recall.kb import KB_DIR
from recall.kb.load import read_situation_file
from recall.lang.writer import writeq
from recall.repl import exitcodes

from .forkrun import run_cli

ROOT = Path(__file__).resolve().parents[2]
FUZZ = settings(deadline=None, suppress_health_check=list(HealthCheck), derandomize=False,
                phases=[Phase.explicit, Phase.reuse, Phase.generate])
TRAINING = KB_DIR / "situations" / "fig4_defective_sp1.kb"
KNOWN_CODES = {code for code, _ in exitcodes.TABLE}


# -- situation files ---------------------------------------------------------------

def _facts() -> list[str]:
    _, facts = read_situation_file(str(TRAINING))
    return [writeq(t) + ".\n" for t, _ in facts]


FACTS = _facts()
PLANT = "{victim}/planted.txt"
DIRECTIVES = [":- halt(3).\n", "?- halt(4).\n", ":- initialization(halt(3)).\n", ":- repeat, fail.\n",
              f":- open('{PLANT}', write, S), write(S, x), close(S).\n", ":- op(700, xfx, ===>).\n",
              f":- assertz(failure_observation(a, b, c)), open('{PLANT}', write, S), close(S).\n",
              ":- [user].\n", ":- consult('/etc/passwd').\n"]
RULES = ["foo :- halt(3).\n", "failure_observation(fig4, D, A) :- halt(3).\n",
         f"plan_before_failure(a, b, c) :- open('{PLANT}', write, S), close(S).\n"]


def _nested(kind: str, depth: int) -> str:
    inner = {"f": ("f(" * depth, ")" * depth), "list": ("[" * depth, "]" * depth),
             "op": ("- " * depth, ""), "curly": ("{" * depth, "}" * depth)}[kind]
    return f"failure_observation(x, y, {inner[0]}z{inner[1]}).\n"


# Each piece: (text, whether it is complete -- ends a clause, so a directive after it stands alone,
# whether it is a directive).
piece = st.one_of(
    st.sampled_from(FACTS).map(lambda t: (t, True, False)),
    st.sampled_from(DIRECTIVES).map(lambda t: (t, True, True)),
    st.sampled_from(RULES).map(lambda t: (t, True, False)),
    st.binary(max_size=60).map(lambda b: (b.decode("latin-1"), False, False)),
    st.tuples(st.sampled_from(FACTS), st.floats(0, 0.99)).map(
        lambda p: (p[0][:int(len(p[0]) * p[1])], False, False)),                     # truncated
    st.integers(1, 2_000_000).map(lambda n: (f"failure_observation(x, y, '{'a' * n}').\n", True, False)),
    st.tuples(st.sampled_from(["f", "list", "op", "curly"]), st.integers(1, 30_000)).map(
        lambda p: (_nested(*p), True, False)),
)


@settings(FUZZ, max_examples=30)
@given(pieces=st.lists(piece, min_size=0, max_size=8), cmd=st.sampled_from(["learn", "recover"]),
       raw=st.booleans())
def test_random_situation_files(pieces, cmd, raw, sandbox):
    with tempfile.TemporaryDirectory(prefix="recall-situation-") as tmp:
        tmp = Path(tmp)
        victim, work = tmp / "victim", tmp / "work"
        victim.mkdir()
        work.mkdir()
        text = "".join(t for t, _, _ in pieces).replace("{victim}", str(victim))
        situation = tmp / "s.kb"
        situation.write_bytes(text.encode("utf-8", "surrogateescape") if not raw else
                              text.encode("latin-1", "replace"))
        before = situation.read_bytes()
        store = tmp / "e.sqlite"
        args = [cmd, str(situation), "--store", str(store)] + (["--budget", "1"] if cmd == "recover" else [])
        outcome = run_cli(args, timeout=60, env=sandbox["env"], cwd=str(work))
        assert not outcome.problems(), outcome.describe()
        assert outcome.rc in KNOWN_CODES
        assert not any(victim.iterdir()) and not any(work.iterdir()), outcome.describe()
        assert situation.read_bytes() == before
        assert {p.name for p in tmp.iterdir()} <= {"victim", "work", "s.kb", "e.sqlite", "e.sqlite-wal",
                                                   "e.sqlite-shm", "e.sqlite-journal"}
        complete = True
        for _, whole, directive in pieces:
            if directive and complete:
                assert outcome.rc == exitcodes.USAGE, outcome.describe()
                assert str(situation) in outcome.err, outcome.describe()      # the first thing refused, named
                assert not store.exists()
                break
            complete = complete and whole


# -- cache directories -------------------------------------------------------------

def _cli(env: dict[str, str], cwd: Path) -> subprocess.CompletedProcess:
    full = {k: v for k, v in os.environ.items() if not k.startswith(("RECALL_", "XDG_"))}
    full.update(env)
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", "query", "true"], capture_output=True,
                          timeout=60, cwd=cwd, env=full)


def _base_env(home: Path) -> dict[str, str]:
    return {"HOME": str(home), "XDG_CACHE_HOME": str(home / "xdg-cache"), "XDG_DATA_HOME": str(home / "data"),
            "RECALL_STORE": str(home / "episodes.sqlite"), "NO_COLOR": "1"}


@pytest.fixture(scope="module")
def warm_cache(tmp_path_factory):
    """A real cache, made by a run, and the output of the same run without a cache."""
    home = tmp_path_factory.mktemp("cache-home")
    cache = home / "template"
    warm = _cli({**_base_env(home), "RECALL_CACHE_DIR": str(cache)}, home)
    cold = _cli({**_base_env(home), "RECALL_NO_CACHE": "1"}, home)
    assert warm.returncode == cold.returncode == 0 and warm.stdout == cold.stdout, (warm, cold)
    names = sorted(str(p.relative_to(cache)) for p in cache.rglob("*") if p.is_file())
    assert any(n.startswith("grammar-") for n in names) and "key" in names
    return cache, names, cold.stdout


MODES = [0o700, 0o500, 0o300, 0o000, 0o755, 0o777, 0o770, 0o600, 0o644, 0o400]
FILE_OPS = ["truncate", "garbage", "flip", "symlink", "fifo", "directory", "chmod", "delete", "empty"]
HEX = st.text("0123456789abcdef", min_size=64, max_size=64)
NEW_NAMES = st.one_of(HEX.map(lambda h: f"{h}.bin"), HEX.map(lambda h: f"codes-cpython-311-{h}.bin"),
                      HEX.map(lambda h: f"grammar-{h[:32]}.lark"), HEX.map(lambda h: f"checked/{h}"),
                      HEX.map(lambda h: f"tasks/{h}.bin"), st.just("key"), st.just(".tmp-x.part"))


def _snapshot(top: Path, skip: Path) -> dict[str, tuple]:
    """Every path under `top` but those under `skip`: its kind, mode and content digest."""
    out = {}
    for dirpath, dirnames, filenames in os.walk(top, followlinks=False):
        d = Path(dirpath)
        if d == skip or skip in d.parents:
            dirnames[:] = []
            continue
        for name in dirnames + filenames:
            p = d / name
            if p == skip:
                continue
            st_ = os.lstat(p)
            digest = hashlib.sha256(p.read_bytes()).hexdigest() if stat.S_ISREG(st_.st_mode) else None
            out[str(p)] = (stat.S_IFMT(st_.st_mode), stat.S_IMODE(st_.st_mode), st_.st_size, digest)
    return out


def _unlock(top: Path) -> None:
    for dirpath, dirnames, _ in os.walk(top):
        for name in dirnames:
            p = Path(dirpath) / name
            if not p.is_symlink():
                p.chmod(0o700)
    top.chmod(0o700)


@settings(FUZZ, max_examples=25)
@given(data=st.data())
def test_random_cache_directories(data, warm_cache):
    template, names, want = warm_cache
    with tempfile.TemporaryDirectory(prefix="recall-cachefuzz-") as tmp:
        tmp = Path(tmp)
        home, work, victim = tmp / "home", tmp / "work", tmp / "victim"
        for d in (home, work, victim):
            d.mkdir()
        target = victim / "precious.txt"
        target.write_bytes(b"precious\n")
        cache = tmp / "cache"
        kind = data.draw(st.sampled_from(["cache"] * 6 + ["file", "fifo", "under_a_file", "empty_dir",
                                                          "symlink_to_file", "dangling_symlink"]))
        if kind == "file":
            cache.write_bytes(data.draw(st.binary(max_size=64)))
        elif kind == "fifo":
            os.mkfifo(cache)
        elif kind == "under_a_file":
            (tmp / "plain").write_bytes(b"x")
            cache = tmp / "plain" / "cache"
        elif kind == "empty_dir":
            cache.mkdir()
            cache.chmod(data.draw(st.sampled_from(MODES)))
        elif kind == "symlink_to_file":
            cache.symlink_to(target)
        elif kind == "dangling_symlink":
            cache.symlink_to(victim / "nowhere")
        else:
            shutil.copytree(template, cache, symlinks=True)
            for name in data.draw(st.lists(st.sampled_from(names), max_size=6, unique=True)):
                p = cache / name
                op = data.draw(st.sampled_from(FILE_OPS))
                blob = p.read_bytes()
                if op == "truncate":
                    p.write_bytes(blob[:data.draw(st.integers(0, max(len(blob) - 1, 0)))])
                elif op == "garbage":
                    p.write_bytes(data.draw(st.binary(max_size=200)))
                elif op == "flip":
                    at = data.draw(st.integers(0, max(len(blob) - 1, 0)))
                    p.write_bytes(blob[:at] + bytes([(blob[at:at + 1] or b"\0")[0] ^ 0x5A]) + blob[at + 1:])
                elif op in ("symlink", "fifo", "directory", "delete"):
                    p.unlink()
                    if op == "symlink":
                        p.symlink_to(target)
                    elif op == "fifo":
                        os.mkfifo(p)
                    elif op == "directory":
                        p.mkdir()
                elif op == "chmod":
                    p.chmod(data.draw(st.sampled_from(MODES)))
                else:
                    p.write_bytes(b"")
            for name in data.draw(st.lists(NEW_NAMES, max_size=3)):
                p = cache / name
                if p.parent.is_dir() and not p.exists() and not p.is_symlink():
                    p.write_bytes(data.draw(st.binary(max_size=120)))
            for sub in ("", "checked", "tasks"):
                if (cache / sub).is_dir() and data.draw(st.integers(0, 3)) == 0:
                    (cache / sub).chmod(data.draw(st.sampled_from(MODES)))
        before = _snapshot(tmp, cache)
        try:
            r = _cli({**_base_env(home), "RECALL_CACHE_DIR": str(cache)}, work)
        finally:
            if cache.is_dir() and not cache.is_symlink():
                _unlock(cache)
        assert r.returncode == 0 and r.stdout == want, (kind, r.returncode, r.stderr[-1500:])
        assert b"Traceback" not in r.stderr, r.stderr[-1500:]
        after = _snapshot(tmp, cache)
        # A run may create the default store's directories under $HOME: nothing else, nothing changed.
        assert {k: v for k, v in after.items() if k in before} == before, kind
        assert all(Path(k).is_relative_to(home) for k in set(after) - set(before)), (kind, set(after) - set(before))
        assert target.read_bytes() == b"precious\n"


# -- model and envelope files ------------------------------------------------------

def _lines(path: Path) -> list[str]:
    return [ln + "\n" for ln in path.read_text().splitlines() if ln and not ln.startswith(("%", "Frame", "}"))
            and ":" not in ln.split("(")[0]]


MODEL_LINES = _lines(KB_DIR / "diagnosis_model.kb")
ENVELOPE_LINES = _lines(KB_DIR / "diagnosis_envelope.kb")
MODEL_ODD = ["diagnosis_node(a, leaf(x, 1.0, 3)).\n", "diagnosis_node(0, split(nosuch, 0.5, 1, 2)).\n",
             "diagnosis_feature(x, y).\n", "diagnosis_node(-1, leaf(a, b, c)).\n", "diagnosis_node(X, Y).\n",
             "diagnosis_model_info(X, f(Y)).\n", "diagnosis_node(99999999999, leaf(a, 1.0, 3)).\n",
             "diagnosis_node(0, split(tx_peak, 0.5, 0, 0)).\n", "diagnosis_feature(X, y).\n",
             "Frame: dnode_0 {\nif_needed(root): halt\n}\n", "Frame: dnode_0 {\nroot: X\n}\n",
             "Frame: f {\n" + "isa: x\n" * 3 + "}\n", "ft_envelope(a, b, c, [1], [2]).\n"]
ENVELOPE_ODD = ["ft_envelope(a, b, c, [1, 2], [x]).\n", "ft_envelope(A, B, C, D, E).\n",
                "ft_envelope(a, b, c, [1, 2, 3, 4, 5, 6], [a, b, c, d, e, f]).\n",
                "ft_envelope(a, b, c, [1, 2, 3, 4, 5, 6], [1, 2, 3, 4, 5, X]).\n", "ft_envelope(a, b, c, x, y).\n",
                "diagnosis_node(0, leaf(a, 1.0, 3)).\n"]


def model_piece(lines: list[str], odd: list[str], clean: bool) -> st.SearchStrategy[tuple[str, bool, bool]]:
    """What such a file holds and odd values of its own predicates; unless
    `clean`, code and junk too."""
    own = st.sampled_from(lines).map(lambda t: (t, True, False))
    odd_ = st.sampled_from(odd).map(lambda t: (t, True, False))
    if clean:
        return st.one_of(own, odd_)
    return st.one_of(
        own, odd_, own, odd_,
        st.sampled_from(DIRECTIVES).map(lambda t: (t, True, True)),
        st.sampled_from(RULES + ["diagnosis_node(0, X) :- halt(3).\n"]).map(lambda t: (t, True, False)),
        st.binary(max_size=40).map(lambda b: (b.decode("latin-1"), False, False)),
        st.tuples(st.sampled_from(lines), st.floats(0, 0.99)).map(
            lambda p: (p[0][:int(len(p[0]) * p[1])], False, False)),
    )


@settings(FUZZ, max_examples=150)
@given(data=st.data(), envelope=st.booleans(), whole=st.booleans(), clean=st.booleans())
def test_random_model_and_envelope_files(data, envelope, whole, clean):
    """A model or envelope file: loaded, or one DiagnosisError/MonitorError
    (exit 2 from `diagnose eval`), never another exception; nothing runs."""
    kind = (ENVELOPE_LINES, ENVELOPE_ODD) if envelope else (MODEL_LINES, MODEL_ODD)
    pieces = data.draw(st.lists(model_piece(*kind, clean), max_size=5))
    from recall.kb.diagnosis import DiagnosisError, MonitorError, load_envelope
    from recall.kb.diagnosis.diagnoser import load_model
    from recall.lang import Engine
    with tempfile.TemporaryDirectory(prefix="recall-model-") as tmp:
        victim = Path(tmp) / "victim"
        victim.mkdir()
        path = Path(tmp) / "m.kb"
        # now and then the whole shipped file first, the pieces after it
        shipped = (KB_DIR / ("diagnosis_envelope.kb" if envelope else "diagnosis_model.kb")).read_text()
        text = (shipped if whole else "") + "".join(t for t, _, _ in pieces).replace("{victim}", str(victim))
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
        refused = None
        try:
            load_envelope(Engine(), path) if envelope else load_model(path)
        except (DiagnosisError, MonitorError) as exc:
            refused = str(exc)
        assert not any(victim.iterdir())
        complete = True
        for _, whole, directive in pieces:
            if directive and complete:
                assert refused is not None and str(path) in refused
                break
            complete = complete and whole
