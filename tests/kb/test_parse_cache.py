"""The parse cache: a warm start reads it, a corrupt entry is rebuilt with a note, never trusted."""
import os
import subprocess
import sys

from recall.lang import Engine, clause_cache
from recall.lang.parse_cache import CODE_FORMAT, FORMAT


def run(tmp_path, *argv, **env):
    e = dict(os.environ, RECALL_CACHE_DIR=str(tmp_path / "cache"), **env)
    return subprocess.run([sys.executable, "-m", "recall", *argv], capture_output=True, text=True, timeout=300, env=e)


def entries(tmp_path):
    return sorted((tmp_path / "cache").glob("*.bin"))


def test_cold_then_warm_then_corrupt(tmp_path):
    prog = tmp_path / "p.pl"
    prog.write_text("greet(X) :- atom_concat(hello_, X, Y), write(Y), nl.\n")
    cold = run(tmp_path, "run", str(prog), "-g", "greet(world)")
    assert cold.returncode == 0 and cold.stdout == "hello_world\n"
    made = entries(tmp_path)
    formats = {"codes": CODE_FORMAT, "compiled": clause_cache.FORMAT}
    assert made and all(p.read_bytes().startswith(formats.get(p.name.split("-")[0], FORMAT)) for p in made)
    assert any(p.name.startswith("compiled-") for p in made)       # the rule's compiled clause is kept
    warm = run(tmp_path, "run", str(prog), "-g", "greet(world)")
    assert warm.returncode == 0 and warm.stdout == "hello_world\n" and "corrupt" not in warm.stderr
    for p in made:                          # flip bytes in every entry: none may be trusted
        data = bytearray(p.read_bytes())
        data[-5] ^= 0xFF
        p.write_bytes(bytes(data))
    bad = run(tmp_path, "run", str(prog), "-g", "greet(world)")
    assert bad.returncode == 0 and bad.stdout == "hello_world\n"
    assert "corrupt" in bad.stderr and "Traceback" not in bad.stderr
    again = run(tmp_path, "run", str(prog), "-g", "greet(world)")
    assert again.returncode == 0 and "corrupt" not in again.stderr      # rebuilt


def test_changed_text_is_parsed_again(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    f = tmp_path / "k.pl"
    f.write_text("v(1).\n")
    e = Engine()
    e.consult_file(str(f))
    f.write_text("v(2).\n")
    e2 = Engine()
    e2.consult_file(str(f))
    assert [s["X"] for s in e2.solve_text("v(X)")] == [2]


def test_the_cache_can_be_turned_off(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "off"))
    monkeypatch.setenv("RECALL_NO_CACHE", "1")
    f = tmp_path / "k.pl"
    f.write_text("v(1).\n")
    Engine().consult_file(str(f))
    assert not (tmp_path / "off").exists()


def test_op_directives_survive_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    f = tmp_path / "ops.pl"
    f.write_text(":- op(700, xfx, ===>).\nrule(a ===> b).\n")
    for _ in range(2):                      # cold, then from the cache
        e = Engine()
        e.consult_file(str(f))
        assert [str(s["X"]) for s in e.solve_text("rule(X ===> Y), X == a")]


def test_a_clause_is_compiled_on_its_first_call(tmp_path, monkeypatch):
    """Loading does not generate code for clauses no goal calls; the first call
    generates it, and later calls run that code, with the same answers."""
    monkeypatch.setenv("RECALL_CACHE_DIR", str(tmp_path / "cache"))
    f = tmp_path / "k.pl"
    f.write_text("len([], 0).\nlen([_|T], N) :- len(T, M), N is M + 1.\nunused(X) :- len(X, _).\n")
    e = Engine()
    e.consult_file(str(f))
    clauses = {k: e.preds[k].clauses for k in (("len", 2), ("unused", 1))}
    assert all(not hasattr(c.fn, "source") for cs in clauses.values() for c in cs)
    assert [s["N"] for s in e.solve_text("len([a, b, c], N)")] == [3]
    assert all(hasattr(c.fn, "source") for c in clauses[("len", 2)])
    assert not hasattr(clauses[("unused", 1)][0].fn, "source")
    assert [s["N"] for s in e.solve_text("len([a, b], N)")] == [2]


def test_code_compiled_after_loading_is_kept_for_the_next_run(tmp_path):
    prog = tmp_path / "p.pl"
    prog.write_text("greet(X) :- atom_concat(hello_, X, Y), write(Y), nl.\n")
    assert run(tmp_path, "run", str(prog), "-g", "greet(world)").stdout == "hello_world\n"
    codes = [p for p in entries(tmp_path) if p.name.startswith("codes")]
    assert any(str(prog).encode() in p.read_bytes() for p in codes)          # the clause's code
    warm = run(tmp_path, "run", str(prog), "-g", "greet(world)")
    assert warm.stdout == "hello_world\n" and "corrupt" not in warm.stderr
