"""A campaign on the simulated cell for the monitoring and diagnosis tests."""
from __future__ import annotations

from recall.kb import KB_DIR
from recall.kb.diagnosis.campaign import Campaign
from recall.lang import Engine
from recall.lang.terms import to_list
from recall.sim.cell import Cell
from recall.sim.layout import CellLayout


def cell_campaign() -> Campaign:
    holder: dict[str, CellLayout] = {}
    c = Campaign(lambda faults, seed: Cell(holder["layout"], faults, seed=seed))
    holder["layout"] = CellLayout.from_facts(c.layout)
    return c


def fig4_plan(campaign: Campaign):
    """The Fig. 4 plan before the failure plus the failed cb1 assembly."""
    e = Engine()
    e.consult_file(str(KB_DIR / "situations" / "fig4_defective_sp1.kb"))
    plan = to_list(e.once_text("plan_before_failure(fig4, _, P)")["P"])
    failed = e.once_text("failure_situation(fig4, _, _, F)")["F"]
    demo = to_list(e.once_text("recovery_demonstration(fig4, D)")["D"])
    return campaign.states_of(plan + [failed]), plan, failed, demo
