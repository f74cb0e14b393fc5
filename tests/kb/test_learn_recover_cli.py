"""`recall learn` and `recall recover`: outputs, exit codes, nothing stored on rejection."""
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).parents[2]
TRAINING = ROOT / "kb" / "situations" / "fig4_defective_sp1.kb"
SITUATIONS = ROOT / "kb" / "situations"


def recall(*args):
    return subprocess.run([sys.executable, "-m", "recall.repl.cli", *args], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)


def test_learn_then_recover(tmp_path):
    store = str(tmp_path / "e.sqlite")
    learned = recall("learn", str(TRAINING), "--store", store, "--json")
    assert learned.returncode == 0, learned.stderr
    data = json.loads(learned.stdout)
    assert set(data) == {"key", "skeleton", "episode"}
    assert data["key"]["diagnosis"].startswith("defective_assembly(")
    assert len(data["skeleton"]) == 9
    assert [s["cluster"] for s in data["skeleton"]] == [False, True, False, False, False, False, True, False, False]
    assert all(set(s) == {"ops", "features", "cluster"} for s in data["skeleton"])
    rec = recall("recover", str(SITUATIONS / "shaft_lever.kb"), "--store", store, "--json")
    assert rec.returncode == 0, rec.stderr
    out = json.loads(rec.stdout)
    assert set(out) == {"episode", "plan", "length", "solved_by", "unsolvable", "reason", "expanded", "generated",
                        "seconds", "search_seconds", "valid", "optimal", "cost", "order", "heuristic", "reuse"}
    assert isinstance(out["optimal"], bool) and out["cost"] == out["length"]
    assert out["valid"] is True and out["length"] == len(out["plan"]) and out["episode"] == data["episode"]
    assert out["solved_by"] in ("skeleton", "fallback") and out["unsolvable"] is False
    assert out["reuse"] in (("lookup", "search") if out["solved_by"] == "skeleton" else (None,))
    text = recall("learn", str(TRAINING), "--store", store)
    assert text.stdout.startswith("?- failure_recovery_episode(") and "Plan_skeleton = [" in text.stdout


def test_no_episode_is_planned_by_search_and_says_so(tmp_path):
    r = recall("recover", str(SITUATIONS / "fewer_pegs.kb"), "--store", str(tmp_path / "none.sqlite"), "--json")
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["solved_by"] == "search" and out["valid"] and out["episode"] is None


def test_no_episode_with_require_episode_exits_3(tmp_path):
    r = recall("recover", str(SITUATIONS / "fewer_pegs.kb"), "--store", str(tmp_path / "none.sqlite"),
               "--require-episode")
    assert r.returncode == 3 and "demonstration is needed" in r.stderr


def test_invalid_demonstration_is_rejected_and_nothing_stored(tmp_path):
    bad = tmp_path / "bad.kb"
    text = TRAINING.read_text().replace("    store_tool(scara, gp_2, tp_2),\n    get_tool(scara, gp_3, tp_3),\n"
                                        "    disassemble(scara, gp_3, peg_o1",
                                        "    disassemble(scara, gp_3, peg_o1", 1)
    bad.write_text(text)
    store = tmp_path / "e.sqlite"
    r = recall("learn", str(bad), "--store", str(store))
    assert r.returncode == 1
    assert "step 2 disassemble(scara,gp_3,peg_o1,peg2" in r.stderr and "nothing stored" in r.stderr
    assert "Traceback" not in r.stderr
    from recall.kb.episodes.store import EpisodeStore
    with EpisodeStore(store) as s:
        assert s.count() == 0


def test_bad_situation_files(tmp_path):
    broken = tmp_path / "broken.kb"
    broken.write_text("failure_situation(x, cranfield, defective_assembly(o, sp1, cranfield, fix_1),\n")
    r = recall("learn", str(broken), "--store", str(tmp_path / "e.sqlite"))
    assert r.returncode == 2 and f"{broken}:" in r.stderr and "Traceback" not in r.stderr
    wrong = tmp_path / "wrong.kb"
    wrong.write_text("failure_situation(w, cranfield, defective_assembly(o, sp1, cranfield, fix_1),"
                     " assemble(scara, gp_2, o2, cb1, cross_bar, cranfield, fix_1)).\n"
                     "plan_before_failure(w, cranfield, [get_tool(scara, gp_9, tp_1)]).\n")
    r = recall("recover", str(wrong), "--store", str(tmp_path / "e.sqlite"))
    assert r.returncode == 2 and "step 1" in r.stderr and "Traceback" not in r.stderr
    # a failure state the kb cannot hold: an observed fact that is no fluent of the kb
    odd = tmp_path / "odd.kb"
    odd.write_text((SITUATIONS / "fig4_defective_sp1.kb").read_text()
                   + "\nfailure_observation(fig4, [], [levitating(obj_1)]).\n")
    for extra in ([], ["--unguided"]):
        r = recall("recover", str(odd), "--store", str(tmp_path / "e.sqlite"), *extra)
        assert r.returncode == 2 and "levitating(obj_1)" in r.stderr and "Traceback" not in r.stderr
    for cmd in ("learn", "recover"):
        assert recall(cmd, "--help").returncode == 0


def test_top_level_commands_for_episodes(tmp_path):
    import os
    store = tmp_path / "e.sqlite"
    assert recall("learn", str(TRAINING), "--store", str(store)).returncode == 0
    env = dict(os.environ, RECALL_STORE=str(store))
    script = ("failure_recovery_episode(assemble(_,_,_,cb1,_,_,_), D, [First|_]).\n"
              "show_episode(1).\n"
              f"recover('{SITUATIONS / 'fewer_pegs.kb'}').\n"
              "plan(no_such_problem).\n")
    r = subprocess.run([sys.executable, "-m", "recall.repl.cli"], input=script, capture_output=True, text=True,
                       timeout=600, cwd=ROOT, env=env)
    assert "D = defective_assembly(" in r.stdout and "First = [place(" in r.stdout
    assert "Plan_skeleton = [" in r.stdout and "[ [ disassemble(" in r.stdout
    assert "plan of 16 steps from episode 1" in r.stdout
    assert "no_such_problem" in r.stderr and "Traceback" not in r.stderr


def test_an_unknown_order_is_refused_naming_the_choices(tmp_path):
    r = recall("recover", str(SITUATIONS / "shaft_lever.kb"), "--store", str(tmp_path / "s.sqlite"), "--order", "g")
    assert r.returncode == 2 and "paper" in r.stderr and "f" in r.stderr and "Traceback" not in r.stderr


def test_an_episode_from_an_older_kb_is_skipped_with_a_warning(tmp_path):
    """A stored skeleton naming an abstract operation no operator of this kb
    abstracts to (a store from an older kb): a warning names the episode,
    it is skipped, and the complete search recovers."""
    from recall.kb.episodes.store import EpisodeStore
    from recall.lang import read_term
    store = tmp_path / "old.sqlite"
    key, _ = read_term("k(assemble(R, T, O2, C2, P, Prod, F), defective_assembly(O1, C1, Prod, F), "
                       "[[frobnicate(O1), []], [assemble(O2, C2), []]])")
    with EpisodeStore(store) as s:
        s.add(key.args[0], key.args[1], key.args[2], read_term("[]")[0], source="an older kb")
    r = recall("recover", str(TRAINING), "--store", str(store), "--json")
    out = json.loads(r.stdout)
    assert r.returncode == 0 and out["valid"] and out["solved_by"] == "fallback" and out["expanded"] < 1000
    assert "warning: episode 1" in r.stderr and "frobnicate" in r.stderr and "Traceback" not in r.stderr
