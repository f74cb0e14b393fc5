"""`recall supervise`, `recall campaign` and `recall demo` from the command line:
the JSON report, a second product recovered from the learned episode with
--operator none, and bad input (exit 2, the store unchanged)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from recall.kb.episodes.store import EpisodeStore
from recall.repl.cli import main
from recall.repl.cmd_demo import situation_runs

SUPERVISE_KEYS = {"problem", "completed", "ops_executed", "failures", "belief_matches_sensors", "wall_seconds"}
FAILURE_KEYS = {"op", "elementary", "diagnosis", "truth", "recovered_by", "episode", "recovery_plan",
                "recovery_seconds", "learned_episode"}
CAMPAIGN_KEYS = {"products", "completed", "failures", "detected", "diagnosis_correct", "recovered_by",
                 "interventions_by_product", "crashes", "wall_seconds"}


def recall(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.run([sys.executable, "-m", "recall", *args], capture_output=True, text=True, env=env,
                          cwd=cwd, timeout=600)


def plan_file(tmp_path: Path, name: str) -> tuple[Path, str]:
    from recall.lang import writeq
    prefix, fault = {n: (p, f) for n, p, f in situation_runs()}[name]
    path = tmp_path / f"{name}.plan"
    path.write_text("".join(writeq(op) + "\n" for op in prefix))
    return path, fault


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """A store with the Fig. 5 episode, learned by `recall supervise --operator scripted`."""
    d = tmp_path_factory.mktemp("cli")
    store = d / "episodes.sqlite"
    plan, fault = plan_file(d, "fig4_defective_sp1")
    r = recall("supervise", "--plan", str(plan), "--fault", fault, "--store", str(store), "--operator", "scripted",
               "--json", "--seed", "1")
    return d, store, r


def test_supervise_json_of_the_fig4_story(learned):
    d, store, r = learned
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert SUPERVISE_KEYS <= set(data) and data["completed"] and data["belief_matches_sensors"]
    (f,) = data["failures"]
    assert FAILURE_KEYS <= set(f)
    assert f["recovered_by"] == "operator" and f["episode"] is None and len(f["recovery_plan"]) == 24
    assert f["truth"] == ["defective:sp1@cb1"] and f["learned_episode"] == 1
    with EpisodeStore(store) as s:
        assert s.count() == 1


def test_a_second_product_recovered_from_that_episode_with_operator_none(learned):
    d, store, _ = learned
    plan, fault = plan_file(d, "four_pegs")
    r = recall("supervise", "--plan", str(plan), "--fault", fault, "--store", str(store), "--operator", "none",
               "--json", "--seed", "5")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    (f,) = data["failures"]
    assert data["completed"] and f["recovered_by"] == "episode" and f["episode"] == 1
    assert f["learned_episode"] is None and f["truth"] == [fault]


def test_no_episode_and_operator_none_is_exit_4(tmp_path):
    plan, fault = plan_file(tmp_path, "defective_peg")
    store = tmp_path / "empty.sqlite"
    r = recall("supervise", "--plan", str(plan), "--fault", fault, "--store", str(store), "--operator", "none",
               "--json")
    assert r.returncode == 4, r.stderr
    data = json.loads(r.stdout)
    assert not data["completed"] and data["failures"][0]["recovered_by"] == "none"
    with EpisodeStore(store) as s:
        assert s.count() == 0


@pytest.mark.parametrize("args, message", [
    (["--fault", "defective:nothing@cb1"], "no object or component 'nothing'"),
    (["--fault", "bogus:1"], "unknown kind 'bogus'"),
    (["--fault", "toolbreak:gp_9"], "no tool 'gp_9'"),
    (["--render", "/nonexistent-dir/run.gif"], "no such directory"),
    (["--render", "run.txt"], "expected a .gif or .png file"),
    (["--operator", "no-such-mode-or-file"], "not a mode"),
    (["--problem", "nope"], "no product 'nope'"),
])
def test_bad_arguments_exit_2_and_leave_the_store_unchanged(learned, args, message, capsys):
    _, store, _ = learned
    before = store.stat().st_mtime_ns, store.stat().st_size
    rc = main(["supervise", "--store", str(store), "--operator", "none", *args])
    err = capsys.readouterr().err
    assert rc == 2 and message in err, err
    assert (store.stat().st_mtime_ns, store.stat().st_size) == before


def test_a_demonstration_file_that_does_not_parse_is_exit_2(tmp_path):
    bad = tmp_path / "demos.kb"
    bad.write_text("demonstration(x, assemble(R), d(X), [], [foo(\n")
    store = tmp_path / "s.sqlite"
    r = recall("supervise", "--operator", str(bad), "--store", str(store))
    assert r.returncode == 2 and "demos.kb:" in r.stderr and "Traceback" not in r.stderr
    assert not store.exists()


@pytest.mark.parametrize("text", [
    ":- open('{out}', write, S), write(S, x), close(S).\n",
    "demonstration(x, F, D, [], []) :- open('{out}', write, S), close(S).\n",
])
def test_a_demonstration_file_is_data_never_run(tmp_path, text):
    demos, out = tmp_path / "demos.kb", tmp_path / "written-by-the-file"
    demos.write_text(text.format(out=out))
    r = recall("supervise", "--operator", str(demos), "--store", str(tmp_path / "s.sqlite"))
    assert r.returncode == 2 and "demos.kb:1: only demonstration/5 facts" in r.stderr, r.stderr
    assert not out.exists()


def test_a_demonstration_condition_that_is_a_builtin_never_fits(tmp_path):
    from recall.kb import KB_DIR
    from recall.kb.episodes.demonstrations import instances, read_file
    from recall.kb.episodes.service import situation_from_file

    out = tmp_path / "written-by-a-condition"
    demos = tmp_path / "demos.kb"
    _, domain, situation = situation_from_file(KB_DIR / "situations" / "fig4_defective_sp1.kb", None)
    for condition in (f"open('{out}', write, _)", f"maplist(open('{out}', write), [_])",
                      f"\\+ \\+ open('{out}', write, _)"):
        demos.write_text(f"demonstration(x, F, D, [{condition}], []).\n")
        (d,) = read_file(demos)
        assert instances(domain, d, situation.failure, situation.failed_op, situation.diagnosis) == []
        assert not out.exists(), condition


def test_a_store_path_that_cannot_be_written_is_exit_2(tmp_path):
    (tmp_path / "a-file").write_text("")
    r = recall("supervise", "--store", str(tmp_path / "a-file" / "s.sqlite"), "--operator", "none")
    assert r.returncode == 2 and "cannot create it" in r.stderr
    (tmp_path / "x").write_text("not sqlite")
    r = recall("supervise", "--store", str(tmp_path / "x"), "--operator", "none")
    assert r.returncode == 2 and "not an episode store" in r.stderr
    assert (tmp_path / "x").read_text() == "not sqlite"


def test_a_demonstration_whose_steps_do_not_apply_moves_nothing(tmp_path):
    demos = tmp_path / "demos.kb"
    # the cross bar is held: a demonstration starting by picking another part does not apply
    demos.write_text("demonstration(wrong, assemble(R, T, O, C, P, Prod, Fix), defective_assembly(S, C2, Prod, Fix),\n"
                     "    [], [pickup_part(R, T, S, side_plate)]).\n")
    plan, fault = plan_file(tmp_path, "fig4_defective_sp1")
    store = tmp_path / "s.sqlite"
    r = recall("supervise", "--plan", str(plan), "--fault", fault, "--store", str(store), "--operator", str(demos),
               "--json")
    assert r.returncode == 4
    data = json.loads(r.stdout)
    assert data["ops_executed"] == len(plan.read_text().splitlines())     # nothing after the failure
    with EpisodeStore(store) as s:
        assert s.count() == 0


def test_campaign_bad_kinds_and_plot_path_are_exit_2(tmp_path, capsys):
    assert main(["campaign", "--products", "2", "--faults", "defective,meteor"]) == 2
    assert "unknown fault kind meteor" in capsys.readouterr().err
    assert main(["campaign", "--products", "2", "--plot", str(tmp_path / "none" / "c.png")]) == 2
    assert "no such directory" in capsys.readouterr().err
    assert main(["campaign", "--products", "0"]) == 2
    assert main(["campaign", "--products", "2", "--operator", "ask"]) == 2


def test_campaign_json_and_plot(tmp_path):
    plot = tmp_path / "curve.png"
    r = recall("campaign", "--products", "3", "--seed", "2", "--faults", "slip,toolbreak", "--json",
               "--plot", str(plot))
    assert r.returncode in (0, 1), r.stderr
    data = json.loads(r.stdout)
    assert CAMPAIGN_KEYS <= set(data) and data["products"] == 3 and data["crashes"] == 0
    assert set(data["recovered_by"]) == {"episode", "operator", "planner", "search", "none"}
    assert len(data["interventions_by_product"]) == 3
    assert data["detected"] == data["faults_acted"]
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_recall_demo_tells_the_story_it_computes(tmp_path, capsys):
    store = tmp_path / "demo.sqlite"
    assert main(["demo", "--store", str(store), "--render", str(tmp_path / "fig4.png")]) == 0
    out, err = capsys.readouterr()
    assert err == ""                               # piped: no progress
    assert "Product 1: nominal" in out and "0 failures, completed: True" in out
    assert "Diagnosed from the readings: defective_assembly('obj_#66',sp1,cranfield,fix_1)" in out
    assert "No stored episode fits (0 in the store)" in out and "24. assemble(scara,gp_2,'obj_#76',cb1" in out
    assert "failure_recovery_episode(" in out and "disassemble(Obj_sp1,SP1)" in out
    later = [line for line in out.splitlines() if line.startswith("Product ") and "(" in line and "fault " in line]
    assert len(later) >= 5
    assert out.count("recovered by") >= 5 and "NOT completed" not in out
    with EpisodeStore(store) as s:
        assert s.count() == 1                      # one episode: the family needs no other
    assert (tmp_path / "fig4.png").read_bytes()[:4] == b"\x89PNG"


def test_recall_demo_json_is_what_the_run_computed(tmp_path, capsys):
    store = tmp_path / "demo.sqlite"
    code = main(["demo", "--json", "--store", str(store), "--seed", "3"])
    out, err = capsys.readouterr()
    assert err == ""
    data = json.loads(out)                         # the JSON object alone: no story on stdout
    assert code == data["exit_code"] == 0
    assert data["proved_optimal"] is True and data["plan_length"] == data["plan_cost"] == data["runs"][0]["plan_given_ops"]
    nominal, fig4, *later = data["runs"]
    assert nominal["fault_injected"] is None and nominal["failures"] == [] and nominal["completed"]
    assert nominal["ops_executed"] == data["plan_length"]
    expected = situation_runs()
    assert [(r["situation"], r["fault_injected"], r["plan_given_ops"]) for r in data["runs"][1:]] == \
        [(name, fault, len(prefix)) for name, prefix, fault in expected]
    (f,) = fig4["failures"]
    assert f["recovered_by"] == "operator" and f["episode"] is None and f["truth"] == [fig4["fault_injected"]]
    assert f["recovery_steps"] == len(f["recovery_plan"]) > 0 and f["diagnosis"].startswith("defective_assembly(")
    with EpisodeStore(store) as s:
        assert fig4["learned_episodes"] == [1] and data["episodes_in_store"] == s.count() == 1
    for r in later:
        assert r["completed"] and r["failures"]
        assert all(g["recovered_by"] == "episode" and g["episode"] == 1 and g["truth"] == [r["fault_injected"]]
                   for g in r["failures"])
    assert data["store"] == str(store) and data["wall_seconds"] > 0


@pytest.mark.parametrize("command", ["supervise", "campaign"])
def test_a_fifo_a_device_stdout_and_the_empty_path_are_refused_as_store(tmp_path, command):
    """Refused with exit 2 before anything is opened: a FIFO no longer hangs
    the command (it was read for a header), /dev/null gets no journal."""
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    extra = ["--products", "1"] if command == "campaign" else ["--operator", "none"]
    for store, says in ((str(fifo), "is a FIFO"), ("/dev/null", "is a character device"),
                        ("/dev/stdout", "not an episode store file"), ("", "an empty path")):
        r = subprocess.run([sys.executable, "-m", "recall", command, *extra, "--store", store, "--json"],
                           capture_output=True, text=True, timeout=120, cwd=tmp_path)
        assert r.returncode == 2 and says in r.stderr and r.stdout == "", (store, r.stderr)
    assert sorted(os.listdir(tmp_path)) == ["fifo"]
    assert not any(Path(f"/dev/null{side}").exists() for side in ("-journal", "-wal", "-shm"))


def test_supervise_with_stdout_redirected_to_the_store_file_is_refused(tmp_path):
    out = tmp_path / "out.json"
    with open(out, "w") as fh:
        r = subprocess.run([sys.executable, "-m", "recall", "supervise", "--operator", "none", "--store", str(out),
                            "--json"], stdout=fh, stderr=subprocess.PIPE, text=True, timeout=120)
    assert r.returncode == 2 and "is this command's standard output" in r.stderr
    assert out.read_bytes() == b""


def test_one_unreadable_episode_is_skipped_and_the_run_goes_on(learned, tmp_path):
    import shutil
    import sqlite3
    d, store, _ = learned
    copy = tmp_path / "copy.sqlite"
    shutil.copy(store, copy)
    c = sqlite3.connect(copy)
    c.execute("INSERT INTO episodes (fop_name, fop_arity, fdg_name, fdg_arity, specificity, term, source, created)"
              " SELECT fop_name, fop_arity, fdg_name, fdg_arity, specificity + 99, 'episode(', source, created"
              " FROM episodes WHERE id = 1")
    c.commit()
    c.close()
    plan, fault = plan_file(d, "four_pegs")
    r = recall("supervise", "--plan", str(plan), "--fault", fault, "--store", str(copy), "--operator", "none",
               "--json", "--seed", "5")
    assert r.returncode == 0, r.stderr
    assert "episode 2 is unreadable" in r.stderr and "skipped" in r.stderr
    (f,) = json.loads(r.stdout)["failures"]
    assert f["recovered_by"] == "episode" and f["episode"] == 1


LOCK_HOLDER = """
import sqlite3, sys, time
c = sqlite3.connect(sys.argv[1], isolation_level=None)
c.execute("BEGIN IMMEDIATE")
print("locked", flush=True)
time.sleep(300)
"""


def _hold_lock(store: Path) -> subprocess.Popen:
    with EpisodeStore(store) as s:          # made, in WAL mode, version set: opening it writes nothing
        assert s.count() == 0
    holder = subprocess.Popen([sys.executable, "-c", LOCK_HOLDER, str(store)], stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "locked"
    return holder


def test_a_learned_episode_the_store_refuses_is_a_warning_and_exit_6(tmp_path):
    """The store locked past RECALL_STORE_TIMEOUT when the episode is to be
    written: the product completes, the episode is lost, and that is said
    on stderr, in the JSON and by the exit code (it was exit 0, silent)."""
    store = tmp_path / "s.sqlite"
    holder = _hold_lock(store)
    try:
        plan, fault = plan_file(tmp_path, "fig4_defective_sp1")
        env = dict(os.environ, NO_COLOR="1", RECALL_STORE_TIMEOUT="0.3")
        r = subprocess.run([sys.executable, "-m", "recall", "supervise", "--plan", str(plan), "--fault", fault,
                            "--store", str(store), "--operator", "scripted", "--json", "--seed", "1"],
                           capture_output=True, text=True, env=env, timeout=600)
    finally:
        holder.kill()
        holder.wait()
    assert r.returncode == 6, r.stderr
    assert "warning: a learned episode could not be stored" in r.stderr and "locked by pid" in r.stderr
    data = json.loads(r.stdout)
    assert data["completed"] and data["episode_stored"] is False and "locked" in data["store_error"]
    (f,) = data["failures"]
    assert f["learned_episode"] is None and f["store_error"] == data["store_error"]
    with EpisodeStore(store) as s:
        assert s.count() == 0


def test_a_stored_episode_says_episode_stored(learned):
    _, _, r = learned
    data = json.loads(r.stdout)
    assert data["episode_stored"] is True and data["store_error"] is None
    assert data["failures"][0]["store_error"] is None


def test_campaign_says_the_episodes_the_store_refused(tmp_path):
    store = tmp_path / "s.sqlite"
    holder = _hold_lock(store)
    try:
        env = dict(os.environ, NO_COLOR="1", RECALL_STORE_TIMEOUT="0.2")
        r = subprocess.run([sys.executable, "-m", "recall", "campaign", "--products", "2", "--seed", "2",
                            "--faults", "slip", "--store", str(store), "--json"],
                           capture_output=True, text=True, env=env, timeout=600)
    finally:
        holder.kill()
        holder.wait()
    data = json.loads(r.stdout)
    assert data["episodes_not_stored"] >= 1 and "locked" in data["store_error"], r.stderr
    assert r.stderr.count("warning: a learned episode could not be stored") == data["episodes_not_stored"]
    assert r.returncode == (6 if data["completed"] == 2 else 1)


def test_campaign_and_demo_leave_no_temporary_store_after_a_usage_error(tmp_path):
    env = dict(os.environ, NO_COLOR="1", TMPDIR=str(tmp_path))
    for argv in (["campaign", "--products", "1", "--problem", "nope"],
                 ["demo", "--render", str(tmp_path / "no" / "x.png")]):
        r = subprocess.run([sys.executable, "-m", "recall", *argv], capture_output=True, text=True, env=env,
                           timeout=300)
        assert r.returncode == 2, (argv, r.stderr)
    assert os.listdir(tmp_path) == []


def test_campaign_json_names_its_temporary_store(tmp_path):
    env = dict(os.environ, NO_COLOR="1", TMPDIR=str(tmp_path))
    r = subprocess.run([sys.executable, "-m", "recall", "campaign", "--products", "1", "--faults", "slip", "--json"],
                       capture_output=True, text=True, env=env, timeout=600)
    data = json.loads(r.stdout)
    store = Path(data["store"])
    assert store.parent.parent == tmp_path and store.parent.name.startswith("recall-campaign-") and store.exists()
    assert data["interrupted"] is False and data["episodes_not_stored"] == 0 and data["store_error"] is None


def test_demo_says_the_episode_the_store_refused(tmp_path):
    """The Fig. 5 episode cannot be written (the store locked): said on
    stderr and in the JSON; the later products, which needed it, are not
    completed (exit 1)."""
    store = tmp_path / "s.sqlite"
    holder = _hold_lock(store)
    try:
        env = dict(os.environ, NO_COLOR="1", RECALL_STORE_TIMEOUT="0.2")
        r = subprocess.run([sys.executable, "-m", "recall", "demo", "--store", str(store), "--json"],
                           capture_output=True, text=True, env=env, timeout=600)
    finally:
        holder.kill()
        holder.wait()
    data = json.loads(r.stdout)
    assert data["episodes_not_stored"] == 1 and "locked" in data["store_error"], r.stderr
    assert r.stderr.count("recall demo: warning: a learned episode could not be stored") == 1
    assert r.returncode == data["exit_code"] == 1 and data["episodes_in_store"] == 0


def test_a_foreign_database_and_a_newer_store_are_exit_2_and_left_byte_for_byte(tmp_path):
    import sqlite3
    foreign, newer = tmp_path / "foreign.sqlite", tmp_path / "newer.sqlite"
    c = sqlite3.connect(foreign)
    c.execute("CREATE TABLE invoices (n INTEGER)")
    c.commit()
    c.close()
    with EpisodeStore(newer) as s:
        assert s.count() == 0
    c = sqlite3.connect(newer)
    c.execute("PRAGMA journal_mode=DELETE")
    c.execute("PRAGMA user_version=9")
    c.close()
    for store, says in ((foreign, "not an episode store"), (newer, "schema version 9, newer than version 2")):
        before = store.read_bytes()
        r = recall("supervise", "--operator", "none", "--store", str(store), "--json")
        assert r.returncode == 2 and says in r.stderr and r.stdout == "", r.stderr
        assert store.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == ["foreign.sqlite", "newer.sqlite"]


def test_the_store_lost_during_the_run_is_exit_8_not_a_usage_error(tmp_path, monkeypatch, capsys):
    from recall.kb.episodes.store_base import StoreError, StoreLogic

    def lost(self, *a, **k):
        raise StoreError(f"{self.path}: the connection was lost and not regained in 1 s (RECALL_STORE_TIMEOUT)")
    store = tmp_path / "s.sqlite"
    monkeypatch.setattr(StoreLogic, "matching", lost)
    rc = main(["supervise", "--store", str(store), "--operator", "planner", "--fault", "jam:feeder_sp", "--json"])
    captured = capsys.readouterr()
    assert rc == 8, captured.err
    report = json.loads(captured.out)
    assert "not regained" in report["store_lost"] and not report["completed"]
    assert "the episode store was lost during the run" in captured.err and "Traceback" not in captured.err
