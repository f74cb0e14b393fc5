"""A demonstration whose condition exhausts the memory budget (issue 28) is
skipped for that failure with a warning naming its file:line and the
condition (stderr, and the failure's `warnings` in --json); the other
demonstrations are tried as usual, and with none left the run stops as an
unrecovered failure (exit 4), nothing learned from the skipped one."""
from __future__ import annotations

import json

import pytest

from recall.kb import KB_DIR
from recall.kb.episodes.store import EpisodeStore
from recall.lang import memory, writeq
from recall.repl.cli import main
from recall.repl.cmd_demo import situation_runs


@pytest.fixture(scope="module")
def fig4(tmp_path_factory):
    """The Fig. 4 plan prefix and fault, and the shipped Fig. 5 demonstration's text."""
    d = tmp_path_factory.mktemp("fig4")
    prefix, fault = {n: (p, f) for n, p, f in situation_runs()}["fig4_defective_sp1"]
    plan = d / "fig4.plan"
    plan.write_text("".join(writeq(op) + "\n" for op in prefix))
    src = (KB_DIR / "demonstrations" / "cranfield.kb").read_text()
    start = src.index("demonstration(fig5_replace_side_plate")
    return plan, fault, src[start:src.index("\n\n", start)]


def with_condition(fact: str, condition: str) -> str:
    old = "[represented_by(peg2, Peg2),"
    assert old in fact
    return fact.replace(old, f"[represented_by(peg2, Peg2), {condition},")


def supervise(tmp_path, fig4, demo, *extra):
    plan, fault, _ = fig4
    store = tmp_path / "s.sqlite"
    code = main(["supervise", "--plan", str(plan), "--fault", fault, "--store", str(store),
                 "--operator", str(demo), "--json", *extra])
    return code, store


def test_a_condition_over_the_budget_skips_its_demonstration(tmp_path, capsys, fig4):
    demo = tmp_path / "demo.kb"
    demo.write_text("% a condition that allocates an integer of 2^40 bits\n"
                    + with_condition(fig4[2], "N is 2**(2**40)") + "\n")
    code, store = supervise(tmp_path, fig4, demo)
    out, err = capsys.readouterr()
    said = (f"{demo}:2: demonstration fig5_replace_side_plate: condition N is 2**(2**40) "
            "exhausted the memory budget; the demonstration is skipped")
    assert code == 4 and said in err and "Traceback" not in err
    failure = json.loads(out)["failures"][0]
    assert failure["recovered_by"] == "none" and failure["warnings"] == [said] and said in failure["message"]
    with EpisodeStore(store) as s:
        assert s.count() == 0


def test_a_runaway_recursion_under_a_small_budget_and_the_next_demonstration_shown(tmp_path, capsys, fig4,
                                                                                   monkeypatch):
    kb = tmp_path / "grow.kb"
    kb.write_text("grow(L) :- grow([x|L]).\n")
    demo = tmp_path / "demo.kb"
    demo.write_text("% the first recurses without bound; the second is the shipped one\n"
                    + with_condition(fig4[2], "grow([])") + "\n\n"
                    + fig4[2].replace("fig5_replace_side_plate", "fig5_again") + "\n")
    monkeypatch.setattr(memory, "_limit", memory.rss() + (96 << 20))
    code, store = supervise(tmp_path, fig4, demo, "--kb", str(kb))
    out, err = capsys.readouterr()
    said = (f"{demo}:2: demonstration fig5_replace_side_plate: condition grow([]) "
            "exhausted the memory budget; the demonstration is skipped")
    assert code == 0 and said in err and "Traceback" not in err
    data = json.loads(out)
    assert data["completed"]
    [failure] = data["failures"]
    assert failure["recovered_by"] == "operator" and failure["warnings"] == [said]
    with EpisodeStore(store) as s:
        assert [e.source for e in s.all()] == [f"{demo}:fig5_again"]
