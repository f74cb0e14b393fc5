"""The diagnosis wing: monitoring each elementary operation against the kb's
expectations and force/torque envelope, the monitored dispatcher that runs
task operations on a cell, the learned diagnosis model, and the fault
campaigns it is induced from and scored on.

  monitoring  expectations and envelopes: a reading -> a failure event
  dispatch    task operations -> elementary operations on the cell, monitored
  diagnoser   the learned decision tree and the localization of a failure
  campaign    fault-injection campaigns: training examples, envelopes, scores
  state_updates  each diagnosis's delete/add lists learned from the sensors at the failures
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from recall.kb import wing_door

if TYPE_CHECKING:
    from recall.kb.diagnosis.campaign import Campaign, envelope_kb
    from recall.kb.diagnosis.diagnoser import (
        MODEL_FILE,
        Diagnoser,
        DiagnosisError,
        Features,
        evaluate,
        induce,
        load_model,
    )
    from recall.kb.diagnosis.dispatch import Dispatched, Dispatcher, DispatchError
    from recall.kb.diagnosis.monitoring import (
        ENVELOPE_FILE,
        Envelope,
        FailureEvent,
        Monitor,
        MonitorError,
        knowledge_engine,
        load_envelope,
        op_text,
    )
    from recall.kb.diagnosis.state_updates import ClassUpdate, learn_updates

_ENTRIES = {
    "ENVELOPE_FILE": "monitoring",
    "Envelope": "monitoring",
    "FailureEvent": "monitoring",
    "Monitor": "monitoring",
    "MonitorError": "monitoring",
    "knowledge_engine": "monitoring",
    "load_envelope": "monitoring",
    "op_text": "monitoring",
    "DispatchError": "dispatch",
    "Dispatched": "dispatch",
    "Dispatcher": "dispatch",
    "Diagnoser": "diagnoser",
    "DiagnosisError": "diagnoser",
    "Features": "diagnoser",
    "MODEL_FILE": "diagnoser",
    "evaluate": "diagnoser",
    "induce": "diagnoser",
    "load_model": "diagnoser",
    "ClassUpdate": "state_updates",
    "learn_updates": "state_updates",
    "Campaign": "campaign",
    "envelope_kb": "campaign",
}
__all__ = [
    "Campaign",
    "ClassUpdate",
    "Diagnoser",
    "DiagnosisError",
    "DispatchError",
    "Dispatched",
    "Dispatcher",
    "ENVELOPE_FILE",
    "Envelope",
    "FailureEvent",
    "Features",
    "MODEL_FILE",
    "Monitor",
    "MonitorError",
    "envelope_kb",
    "evaluate",
    "induce",
    "knowledge_engine",
    "learn_updates",
    "load_envelope",
    "load_model",
    "op_text",
]
__getattr__, __dir__ = wing_door(__name__, _ENTRIES)
