"""The simulated Cranfield cell (Pymunk, top view). Knows nothing of lang/ or kb/:
the layout and the elementary ops arrive as plain Python data."""
from .cell import Cell, UnknownOperation
from .executor import RunReport, TaskRecord, run_task_ops
from .faults import FAULT_HELP, Fault, FaultSpecError, parse_fault, parse_faults
from .layout import CellLayout, LayoutError, Pose
from .protocol import CellProtocol
from .readings import Reading

__all__ = ["Cell", "UnknownOperation", "RunReport", "TaskRecord", "run_task_ops", "FAULT_HELP", "Fault",
           "FaultSpecError", "parse_fault", "parse_faults", "CellLayout", "LayoutError", "Pose",
           "CellProtocol", "Reading"]
