"""The supervision wing: the closed loop of the paper's section 5 --
dispatch, monitor, diagnose, recover, and learn from who demonstrates --
and the campaigns of many supervised products.

  supervisor     the loop over one product
  campaign       many faulted products on one store: the learning curve
  demonstrators  who shows a recovery the supervisor cannot find itself
  operation_frames, belief_frames  the plan's operations and the believed state as frames
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from recall.kb import wing_door

if TYPE_CHECKING:
    from recall.kb.supervision.campaign import CampaignError, SupervisedCampaign, parse_kinds
    from recall.kb.supervision.demonstrators import (
        Demonstration,
        DemonstrationRequest,
        NoDemonstrator,
        PlannerDemonstrator,
        ScriptedDemonstrator,
    )
    from recall.kb.supervision.operation_frames import OperationFrames, operator_frames
    from recall.kb.supervision.supervisor import (
        SupervisionResult,
        Supervisor,
        SupervisorError,
        relevant_facts,
        supervisor_engine,
    )

_ENTRIES = {
    "SupervisionResult": "supervisor",
    "Supervisor": "supervisor",
    "SupervisorError": "supervisor",
    "relevant_facts": "supervisor",
    "supervisor_engine": "supervisor",
    "CampaignError": "campaign",
    "SupervisedCampaign": "campaign",
    "parse_kinds": "campaign",
    "Demonstration": "demonstrators",
    "DemonstrationRequest": "demonstrators",
    "NoDemonstrator": "demonstrators",
    "PlannerDemonstrator": "demonstrators",
    "ScriptedDemonstrator": "demonstrators",
    "OperationFrames": "operation_frames",
    "operator_frames": "operation_frames",
}
__all__ = [
    "CampaignError",
    "Demonstration",
    "DemonstrationRequest",
    "NoDemonstrator",
    "OperationFrames",
    "PlannerDemonstrator",
    "ScriptedDemonstrator",
    "SupervisedCampaign",
    "SupervisionResult",
    "Supervisor",
    "SupervisorError",
    "operator_frames",
    "parse_kinds",
    "relevant_facts",
    "supervisor_engine",
]
__getattr__, __dir__ = wing_door(__name__, _ENTRIES)
