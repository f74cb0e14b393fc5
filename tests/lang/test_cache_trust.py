"""The caches cannot be turned into code (issue 28): the cache directory is
checked (the user's own, not group- or world-writable), every file is
authenticated by a MAC under a per-user key before it is unpickled or
unmarshalled, and every write is a temporary file renamed into place --
never through a symlink."""
import hashlib
import marshal
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import pytest

from recall.lang import cache_dir as cache
from recall.lang.parse_cache import CODE_FORMAT

ROOT = Path(__file__).parents[2]
PROGRAM = "greet(X) :- atom_concat(hello_, X, Y), write(Y), nl.\n"


def run(cache_path, *argv, **env):
    e = dict(os.environ, RECALL_CACHE_DIR=str(cache_path), **env)
    return subprocess.run([sys.executable, "-m", "recall", *argv], capture_output=True, text=True, timeout=300,
                          env=e, cwd=ROOT)


def greet(tmp_path, where=None, **env):
    prog = tmp_path / "p.pl"
    prog.write_text(PROGRAM)
    return run(where or tmp_path / "cache", "run", str(prog), "-g", "greet(world)", **env)


def files(where):
    return sorted(p for p in where.iterdir() if p.is_file() and p.name != cache.KEY_NAME)


class Plant:
    """A pickle that, once loaded, creates a file: the proof that it ran."""

    def __init__(self, target):
        self.target = str(target)

    def __reduce__(self):
        return (open, (self.target, "w"))


def test_a_warm_run_reads_its_own_entries_and_the_key_is_private(tmp_path):
    assert greet(tmp_path).stdout == "hello_world\n"
    where = tmp_path / "cache"
    key = where / cache.KEY_NAME
    assert key.stat().st_mode & 0o777 == 0o600 and len(key.read_bytes()) == 32
    assert where.stat().st_mode & 0o777 == 0o700
    names = {p.name for p in files(where)}
    assert any(n.startswith("grammar-") for n in names) and any(n.startswith("codes-") for n in names)
    warm = greet(tmp_path)
    assert warm.stdout == "hello_world\n" and warm.stderr == ""


def _valid(monkeypatch, where, p):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(where))
    data = p.read_bytes()
    return cache.verify(data, data[:data.index(b"\n") + 1], p) is not None


def test_a_tampered_entry_is_ignored_and_rebuilt(tmp_path, monkeypatch):
    greet(tmp_path)
    where = tmp_path / "cache"
    before = {p: p.read_bytes() for p in files(where)}
    assert all(_valid(monkeypatch, where, p) for p in before)
    for p, data in before.items():          # change the payload, keep the MAC
        b = bytearray(data)
        b[-3] ^= 0x55
        p.write_bytes(bytes(b))
    assert not any(_valid(monkeypatch, where, p) for p in before)
    bad = greet(tmp_path)
    assert bad.returncode == 0 and bad.stdout == "hello_world\n" and "Traceback" not in bad.stderr
    assert bad.stderr.count("corrupt or stale") == len(before)          # each one noted
    assert all(_valid(monkeypatch, where, p) for p in before)           # and rebuilt
    assert greet(tmp_path).stderr == ""


def test_a_forged_entry_with_a_recomputed_digest_is_never_loaded(tmp_path):
    """Whoever can write the directory but not read the key cannot make an
    entry recall trusts: a pickle or a code object with a correct SHA-256
    (the old check) is not loaded, so what it would do never happens."""
    greet(tmp_path)
    where = tmp_path / "cache"
    proofs = []
    for i, p in enumerate(files(where)):
        proof = tmp_path / f"ran-{i}"
        proofs.append(proof)
        data = p.read_bytes()
        fmt = data[:data.index(b"\n") + 1]
        if fmt == CODE_FORMAT:
            code = compile(f"open({str(proof)!r}, 'w')\ndef clause_fn(*a):\n    return None\n", "<x>", "exec")
            old = marshal.loads(data[len(fmt) + 32:])
            payload = marshal.dumps({src: code for src in old})
        else:
            payload = pickle.dumps(Plant(proof))
        p.write_bytes(fmt + hashlib.sha256(payload).digest() + payload)
    r = greet(tmp_path)
    assert r.returncode == 0 and r.stdout == "hello_world\n", r.stderr
    assert not any(p.exists() for p in proofs)


def test_a_group_writable_directory_is_refused_with_one_note(tmp_path):
    where = tmp_path / "shared"
    where.mkdir()
    where.chmod(0o777)
    r = greet(tmp_path, where)
    assert r.returncode == 0 and r.stdout == "hello_world\n"
    assert r.stderr.count("running without a cache") == 1 and "group- or world-writable" in r.stderr
    assert list(where.iterdir()) == []


@pytest.mark.skipif(not hasattr(os, "getuid") or os.getuid() != 0, reason="chown needs root")
def test_a_directory_of_another_user_is_refused(tmp_path):
    where = tmp_path / "theirs"
    where.mkdir(mode=0o755)
    os.chown(where, 65534, 65534)
    r = greet(tmp_path, where)
    assert r.returncode == 0 and r.stdout == "hello_world\n" and "owned by another user" in r.stderr
    assert list(where.iterdir()) == []


def test_a_key_file_others_can_read_is_refused(tmp_path):
    greet(tmp_path)
    key = tmp_path / "cache" / cache.KEY_NAME
    key.chmod(0o644)
    r = greet(tmp_path)
    assert r.returncode == 0 and r.stdout == "hello_world\n" and "key file" in r.stderr


def test_a_symlink_planted_at_an_entry_is_not_followed(tmp_path):
    greet(tmp_path)
    where = tmp_path / "cache"
    target = tmp_path / "precious.txt"
    target.write_text("precious\n")
    names = files(where)
    for p in names:
        p.unlink()
        p.symlink_to(target)
    r = greet(tmp_path)
    assert r.returncode == 0 and r.stdout == "hello_world\n", r.stderr
    assert target.read_text() == "precious\n"
    assert all(p.is_file() and not p.is_symlink() for p in names)      # replaced by the rename


@pytest.mark.parametrize("how", ["a file", "under a file", "too long", "home under a file"])
def test_an_unusable_cache_directory_means_no_cache(tmp_path, how):
    f = tmp_path / "plain"
    f.write_text("x")
    env = {}
    where = {"a file": f, "under a file": f / "sub", "too long": tmp_path / ("x" * 300)}.get(how)
    if how == "home under a file":
        env = {"HOME": str(f / "home"), "XDG_CACHE_HOME": ""}
        prog = tmp_path / "p.pl"
        prog.write_text(PROGRAM)
        e = {k: v for k, v in os.environ.items() if k not in ("RECALL_CACHE_DIR", "XDG_CACHE_HOME")}
        e.update(env)
        r = subprocess.run([sys.executable, "-m", "recall", "run", str(prog), "-g", "greet(world)"],
                           capture_output=True, text=True, timeout=300, env=e, cwd=ROOT)
    else:
        r = greet(tmp_path, where)
    assert r.returncode == 0 and r.stdout == "hello_world\n" and "Traceback" not in r.stderr, r.stderr


def test_results_are_the_same_cold_warm_and_without_a_cache(tmp_path):
    args = ["query", "findall(X-Y, (member(X, [c, a, b]), atom_length(X, Y)), L), msort(L, M)"]
    cold = run(tmp_path / "c", *args)
    warm = run(tmp_path / "c", *args)
    off = run(tmp_path / "c", *args, RECALL_NO_CACHE="1")
    assert cold.returncode == 0 and cold.stdout == warm.stdout == off.stdout and cold.stdout


# Where bytes become objects or code: only the module that verifies first.
ALLOWED = {
    "lang/cache_dir.py": {"pickle.loads", "marshal.loads"},      # after the MAC check
    "lang/codegen.py": {"exec("},       # runs code from parse_cache.compile_source (compiled, or verified)
}
PATTERN = re.compile(r"\b(pickle\.loads?|marshal\.loads?|exec\(|eval\(|Lark\.load\b|_load_from_dict)")


def test_no_unverified_load_of_code_or_pickles():
    found = {}
    for folder in ("lang", "kb", "repl", "sim"):
        for p in sorted((ROOT / folder).rglob("*.py")):
            rel = str(p.relative_to(ROOT))
            for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1):
                code = line.split("#", 1)[0]
                for m in PATTERN.finditer(code):
                    what = m.group(1)
                    if rel == "lang/reader.py" and what == "_load_from_dict":
                        continue            # the grammar's tables, as cache_dir.load_pickle returned them
                    if what not in ALLOWED.get(rel, set()):
                        found.setdefault(rel, []).append(f"{n}: {line.strip()}")
    assert not found, found


def test_a_forged_ground_task_is_never_unpickled(tmp_path):
    where = tmp_path / "cache"
    first = run(where, "plan", "--json")
    assert first.returncode == 0, first.stderr
    tasks = sorted((where / "tasks").iterdir())
    tasks = [p for p in tasks if p.name != cache.KEY_NAME]
    assert tasks
    proof = tmp_path / "ran"
    for p in tasks:
        data = p.read_bytes()
        fmt = data[:data.index(b"\n") + 1]
        payload = pickle.dumps(Plant(proof))
        p.write_bytes(fmt + hashlib.sha256(payload).digest() + payload)
    again = run(where, "plan", "--json")
    assert again.returncode == 0 and not proof.exists(), again.stderr
    import json
    a, b = json.loads(first.stdout), json.loads(again.stdout)
    a.pop("seconds"), b.pop("seconds")
    assert a == b


def test_a_fifo_planted_at_an_entry_or_the_key_does_not_hang(tmp_path):
    greet(tmp_path)
    where = tmp_path / "cache"
    for p in files(where)[:2] + [where / cache.KEY_NAME]:
        p.unlink()
        os.mkfifo(p)
    r = greet(tmp_path)                     # subprocess timeout: 300 s; a blocked open would hang
    assert r.returncode == 0 and r.stdout == "hello_world\n", r.stderr


def test_two_versions_sharing_a_cache_keep_their_parse_entries_apart(tmp_path, monkeypatch, capsys):
    """Another version of the modules whose classes an entry pickles reads
    and writes entries of its own: neither finds the other's "corrupt"."""
    from recall.lang import parse_cache
    from recall.lang.operators import STANDARD
    from recall.lang.reader import read_items
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    text = "".join(f"f({i}).\n" for i in range(20))

    def read() -> list:
        return parse_cache.cached_read(read_items, text, "t.pl", STANDARD.copy(), {}, None, consulting=False)
    read()
    ours = set(files(tmp_path / "c"))
    monkeypatch.setattr(parse_cache, "_classes_digest", lambda: b"another version")
    read()
    theirs = set(files(tmp_path / "c")) - ours
    assert len(theirs) == 1
    monkeypatch.undo()
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "c"))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    assert [c.term for c in read()] == [c.term for c in read_items(text)]
    assert "corrupt" not in capsys.readouterr().err
