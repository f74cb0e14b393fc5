"""`recall sim` with no --plan when the planner finds no plan (issue 27)."""
from __future__ import annotations

from recall.repl.cli import main


def test_sim_with_no_plan_for_the_problem_is_exit_1_not_completed(monkeypatch, capsys):
    """The planner finds no plan (an unsolvable product of one's own, say):
    recall sim simulated nothing and called it completed; now exit 1 and
    a message, nothing on stdout."""
    import dataclasses

    import recall.kb.planning as planning
    real = planning.plan_problem

    def no_plan(problem, **kw):
        return dataclasses.replace(real(problem, **kw), plan=[], steps=[], solved=False)
    monkeypatch.setattr(planning, "plan_problem", no_plan)
    assert main(["sim", "--json"]) == 1
    out = capsys.readouterr()
    assert out.out == ""
    assert "recall sim: the planner found no plan for cranfield" in out.err and "nothing to simulate" in out.err
