"""The snapshot of the consulted shipped kb (issue 22 item 1): a warm start
restores it instead of consulting, with exactly the engine consulting
makes; a snapshot that is truncated, forged, foreign, a symlink or cannot be
written is noted once on stderr and rebuilt or bypassed, never trusted."""
import io
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from recall.kb import load
from recall.lang import cache_dir as cache
from recall.lang import consult, snapshot
from recall.lang.frames import frame_store
from recall.lang.terms import Atom, Struct
from recall.lang.writer import writeq
from recall.repl.answers import portray_clause
from recall.repl.kb_predicates import install as kb_predicates

ROOT = Path(__file__).parents[2]
SITUATION = ROOT / "kb" / "situations" / "shaft_lever.kb"


@pytest.fixture
def where(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("RECALL_NO_CACHE", raising=False)
    monkeypatch.setattr(snapshot, "_noted", set())
    return tmp_path / "cache"


def snapshots(where):
    return sorted(where.glob("snapshot-*.bin"))


def engine(**kw):
    return load.load_engine([], prepare=kb_predicates, shipped_model=True, **kw)


def consulting_forbidden(monkeypatch):
    def no(*a, **k):
        raise AssertionError("consulted although a snapshot is kept")
    monkeypatch.setattr(consult, "consult_file", no)
    monkeypatch.setattr(consult, "consult_text", no)


def listing(e) -> str:
    lines = []
    for name, arity in e.preds:
        for s in e.solve_text(f"functor(H, {writeq(Atom(name))}, {arity}), clause(H, B)"):
            lines.append(portray_clause(Struct(":-", (s["H"], s["B"]))))
    return "".join(lines)


def picture(e) -> dict:
    """Everything of an engine a program can see, as text."""
    store = frame_store(e)
    shown = {}
    for name in sorted(store.frames):
        out = io.StringIO()
        e.out = out
        e.once_text(f"show_frame({writeq(Atom(name))})")
        shown[name] = out.getvalue()
    e.out = sys.stdout
    return {"table": [(k, v[0]) for k, v in e.table.items()], "preds": list(e.preds),
            "clauses": {k: [(c.source, c.line, c.nvars, c.fn is None) for c in p.clauses] for k, p in e.preds.items()},
            "listing": listing(e), "frames": shown, "relations": sorted(store.relations), "layouts": store.layouts,
            "ops": e.ops.all_ops(), "flags": e.flags, "loaded": e.loaded_files, "library": sorted(e.library_keys),
            "counters": (e.inferences, e.redos, e.inference_limit),
            "fluents": [writeq(s["X"]) for s in e.solve_text("fluent(X)")],
            "operators": [writeq(s["N"]) for s in e.solve_text("operator(N, _, _, _)")] if ("operator", 4) in e.preds
            else None}


def test_a_warm_load_restores_the_same_engine_without_consulting(where, monkeypatch):
    cold = engine()
    assert len(snapshots(where)) == 1
    expected = picture(cold)
    consulting_forbidden(monkeypatch)
    warm = engine()
    assert picture(warm) == expected
    assert warm.inference_limit == 0 and engine(inference_limit=7).inference_limit == 7


def test_without_a_cache_there_is_no_snapshot(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_NO_CACHE", "1")
    engine()
    assert load.snapshot_key(load.default_kb_files(), kb_predicates, True) is None


def test_user_files_and_closures_are_consulted_not_snapshotted(where, tmp_path):
    mine = tmp_path / "mine.kb"
    mine.write_text("mine(1).\n")
    e = load.load_engine([str(mine)], prepare=kb_predicates)
    assert e.once_text("mine(1)") is not None and not snapshots(where)
    load.load_engine([], prepare=lambda e: None)
    assert not snapshots(where)


def test_a_changed_kb_file_is_another_key_and_the_old_snapshot_goes(where, monkeypatch, tmp_path):
    engine()
    old = snapshots(where)
    extra = tmp_path / "extra.kb"
    extra.write_text("extra_fact(1).\n")
    files = load.default_kb_files() + [str(extra)]
    monkeypatch.setattr(load, "default_kb_files", lambda: files)
    e = engine()
    assert e.once_text("extra_fact(1)") is not None
    extra.write_text("extra_fact(2).\n")
    e = engine()
    assert e.once_text("extra_fact(2)") is not None and e.once_text("extra_fact(1)") is None
    assert len(snapshots(where)) == 2 and old[0] in snapshots(where)     # one per configuration


def test_a_snapshot_holding_what_it_cannot_keep_is_not_written(where):
    e = engine()
    assert snapshot.state_of(e, load._bare(kb_predicates), "k") is not None
    e.tabling = object()
    assert snapshot.state_of(e, load._bare(kb_predicates), "k") is None
    buf = io.BytesIO()
    state = snapshot.state_of(engine(), load._bare(kb_predicates), "k")
    state["flags"]["bad"] = print                      # a function: refused by the writer
    with pytest.raises(pickle.PicklingError):
        snapshot._Writer(buf, protocol=5).dump(state)


class Plant:
    """A pickle that, once loaded, creates a file: the proof that it ran."""

    def __init__(self, target):
        self.target = str(target)

    def __reduce__(self):
        return (open, (self.target, "w"))


def test_an_authentic_snapshot_naming_another_callable_is_never_run(where, tmp_path, capsys):
    """Even with the right MAC (recall's own key), the unpickler resolves
    only the snapshot's own classes: `open` is refused, nothing runs."""
    engine()
    path = snapshots(where)[0]
    proof = tmp_path / "ran"
    cache.write_entry(path, snapshot.FORMAT, pickle.dumps({"key": Plant(proof)}))
    e = engine()
    assert not proof.exists() and e.once_text("fluent(_)") is not None
    assert capsys.readouterr().err.count("engine snapshot") == 1


def run(cache_path, *argv):
    env = dict(os.environ, RECALL_CACHE_DIR=str(cache_path))
    env.pop("RECALL_NO_CACHE", None)
    return subprocess.run([sys.executable, "-m", "recall", *argv], capture_output=True, text=True, timeout=300,
                          env=env, cwd=ROOT)


def query(cache_path):
    return run(cache_path, "query", "findall(N, fluent(N), L), length(L, K), show_frame(dnode_0)")


def _truncate(p):
    p.write_bytes(p.read_bytes()[:len(p.read_bytes()) // 2])


def _foreign(p):
    """Authentic (written with the user's key) but of another key: another version's."""
    data = p.read_bytes()
    payload = data[len(snapshot.FORMAT) + 32:]
    state = pickle.loads(payload)
    state["key"] = "0" * 64
    os.environ["RECALL_CACHE_DIR"] = str(p.parent)
    try:
        cache.write_entry(p, snapshot.FORMAT, pickle.dumps(state, protocol=5))
    finally:
        del os.environ["RECALL_CACHE_DIR"]


def _forged(p):
    payload = pickle.dumps(Plant(p.parent.parent / "ran"))
    p.write_bytes(snapshot.FORMAT + b"\0" * 32 + payload)


def _symlink(p):
    target = p.parent.parent / "precious.txt"
    target.write_text("precious\n")
    p.unlink()
    p.symlink_to(target)


@pytest.mark.parametrize("spoil", [_truncate, _foreign, _forged, _symlink])
def test_a_bad_snapshot_is_noted_once_and_rebuilt(tmp_path, spoil):
    where = tmp_path / "cache"
    good = query(where)
    assert good.returncode == 0 and good.stderr == "", good.stderr
    path = snapshots(where)[0]
    spoil(path)
    bad = query(where)
    assert bad.returncode == 0 and bad.stdout == good.stdout and "Traceback" not in bad.stderr
    assert bad.stderr.count("recall:") == 1 and "engine snapshot" in bad.stderr, bad.stderr
    assert not (tmp_path / "ran").exists()
    assert path.is_file() and not path.is_symlink()
    if spoil is _symlink:
        assert (tmp_path / "precious.txt").read_text() == "precious\n"
    again = query(where)
    assert again.stdout == good.stdout and again.stderr == ""          # rebuilt: trusted again


def test_a_snapshot_that_cannot_be_written_is_bypassed_with_one_note(tmp_path):
    where = tmp_path / "cache"
    good = query(where)
    path = snapshots(where)[0]
    path.unlink()
    path.mkdir()                                   # neither readable as a file nor replaceable
    for _ in range(2):
        r = query(where)
        assert r.returncode == 0 and r.stdout == good.stdout and "Traceback" not in r.stderr
        assert r.stderr.count("recall:") == 1 and "engine snapshot" in r.stderr, r.stderr


def test_a_cache_of_another_user_is_bypassed_with_one_note(tmp_path):
    if os.getuid() != 0:
        pytest.skip("needs root to give the directory away")
    where = tmp_path / "cache"
    good = query(where)
    os.chown(where, 12345, 12345)
    r = query(where)
    assert r.returncode == 0 and r.stdout == good.stdout
    assert r.stderr.count("recall:") == 1 and "owned by another user" in r.stderr, r.stderr


def test_concurrent_cold_runs_agree_and_leave_one_good_snapshot(tmp_path):
    where = tmp_path / "cache"
    env = dict(os.environ, RECALL_CACHE_DIR=str(where))
    env.pop("RECALL_NO_CACHE", None)
    argv = [sys.executable, "-m", "recall", "query", "findall(N, fluent(N), L), length(L, K)"]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=ROOT)
             for _ in range(4)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert len({o for o, _ in outs}) == 1 and all(e == "" for _, e in outs), [e for _, e in outs]
    assert len(snapshots(where)) == 1
    warm = run(where, "query", "findall(N, fluent(N), L), length(L, K)")
    assert warm.stdout == outs[0][0] and warm.stderr == ""


def _plan(r):
    data = json.loads(r.stdout)
    return {k: data[k] for k in data if k not in ("seconds", "nodes_per_s", "search_seconds")}


def test_plan_and_recover_answer_the_same_from_the_snapshot_and_without_a_cache(tmp_path):
    where = tmp_path / "cache"
    store = str(tmp_path / "episodes.sqlite")
    for argv in (["plan", "--json"], ["recover", str(SITUATION), "--json", "--store", store]):
        cold = run(where, *argv)
        warm = run(where, *argv)
        env = dict(os.environ, RECALL_NO_CACHE="1")
        off = subprocess.run([sys.executable, "-m", "recall", *argv], capture_output=True, text=True,
                             timeout=300, env=env, cwd=ROOT)
        assert cold.returncode == warm.returncode == off.returncode == 0, (cold.stderr, warm.stderr, off.stderr)
        assert _plan(cold) == _plan(warm) == _plan(off)
        assert warm.stderr == cold.stderr == ""
    assert len(snapshots(where)) == 2              # the plain kb and the episode kb


def _slots(e) -> list:
    from recall.lang.compile import CStruct, Local
    found, stack = [], [c.head for p in e.preds.values() for c in p.clauses]
    stack += [g for p in e.preds.values() for c in p.clauses for g in c.body]
    while stack:
        x = stack.pop()
        if type(x) is Local:
            found.append(x)
        elif type(x) is CStruct:
            stack.extend(x.args)
    return found


def test_a_restored_kb_holds_one_slot_object_per_number(where):
    """Slots are shared (compile.local_slot), consulted and restored alike:
    a restore unpickles a few hundred of them, not one per occurrence."""
    from recall.lang.compile import local_slot
    engine()
    for e in (engine(), load.load_engine([], shipped=True)):
        slots = _slots(e)
        assert len(slots) > 1000
        assert all(s is local_slot(s.i) for s in slots)
        assert len({id(s) for s in slots}) == len({s.i for s in slots})


def test_the_key_follows_the_files_content_and_the_codes_size_and_time(tmp_path):
    kb, mod = tmp_path / "a.kb", tmp_path / "m.py"
    kb.write_text("p(1).\n")
    mod.write_text("x = 1\n")
    key = snapshot.file_digest([str(kb)], b"config", code=[str(mod)])
    assert key == snapshot.file_digest([str(kb)], b"config", code=[str(mod)])
    kb.write_text("p(2).\n")                                  # same size, other content
    assert snapshot.file_digest([str(kb)], b"config", code=[str(mod)]) != key
    kb.write_text("p(1).\n")
    st = mod.stat()
    os.utime(mod, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert snapshot.file_digest([str(kb)], b"config", code=[str(mod)]) != key
    assert snapshot.file_digest([str(kb)], b"other", code=[str(mod)]) != snapshot.file_digest(
        [str(kb)], b"config", code=[str(mod)])
