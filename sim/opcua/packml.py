"""The PackML state machine (ISA-TR88.00.02, OPC 30050) of the served cell.

A line controller knows a machine by this machine: it presses Start, Hold,
Stop ... and reads the state. The cell's acting states (Starting, Holding,
...) finish as soon as they begin -- the simulator has nothing to wait for --
so each command passes through its acting state to the next wait state, and
every state entered is announced to the listeners (the server writes it to
`PackMLState`).

What the cell does itself: an elementary operation that the controller
stopped on an internal failure (a jam, a broken tool, a collision) takes
Execute to Held; one stopped by a missing input (an empty feeder) to
Suspended; Unhold and Unsuspend bring it back to Execute, where the
supervisor's recovery runs. When every mate sensor is on after an operation
the product is done: Completing, Complete. One departure from the standard,
documented in docs/cell.md: an elementary operation sent in Complete is run
(back in Execute), because a plan may put a tool away after the last mate.

    Idle --Start--> Starting --> Execute --(product done)--> Completing --> Complete
    Execute --Hold | internal failure--> Holding --> Held --Unhold--> Unholding --> Execute
    Execute --Suspend | missing input--> Suspending --> Suspended --Unsuspend--> Unsuspending --> Execute
    Complete | Stopped --Reset--> Resetting --> Idle
    (most states) --Stop--> Stopping --> Stopped
    (any but Aborting, Aborted) --Abort--> Aborting --> Aborted --Clear--> Clearing --> Stopped
"""
from __future__ import annotations

from collections.abc import Callable

STATES = ("Idle", "Starting", "Execute", "Completing", "Complete", "Holding", "Held", "Unholding",
          "Suspending", "Suspended", "Unsuspending", "Stopping", "Stopped", "Aborting", "Aborted",
          "Clearing", "Resetting")
COMMANDS = ("Start", "Hold", "Unhold", "Suspend", "Unsuspend", "Stop", "Abort", "Clear", "Reset")
# the states in which elementary operations run
RUNNING = ("Execute", "Complete")

# command -> (the states it is accepted in, its acting state, the wait state it ends in)
_STOPPABLE = tuple(s for s in STATES if s not in ("Stopping", "Stopped", "Aborting", "Aborted", "Clearing"))
TRANSITIONS: dict[str, tuple[tuple[str, ...], str, str]] = {
    "Start": (("Idle",), "Starting", "Execute"),
    "Hold": (("Execute",), "Holding", "Held"),
    "Unhold": (("Held",), "Unholding", "Execute"),
    "Suspend": (("Execute",), "Suspending", "Suspended"),
    "Unsuspend": (("Suspended",), "Unsuspending", "Execute"),
    "Stop": (_STOPPABLE, "Stopping", "Stopped"),
    "Abort": (tuple(s for s in STATES if s not in ("Aborting", "Aborted")), "Aborting", "Aborted"),
    "Clear": (("Aborted",), "Clearing", "Stopped"),
    "Reset": (("Complete", "Stopped"), "Resetting", "Idle"),
}


class StateError(ValueError):
    """A command the current state does not accept."""


class PackML:
    """The state, the commands and the cell's own transitions.

    `on_enter` is called with each state entered, in order; `on_reset` while
    Resetting (the server rebuilds the cell there)."""

    def __init__(self, on_enter: Callable[[str], None] | None = None,
                 on_reset: Callable[[], None] | None = None) -> None:
        self.state = "Idle"
        self.on_enter = on_enter
        self.on_reset = on_reset

    def _enter(self, state: str) -> None:
        self.state = state
        if self.on_enter is not None:
            self.on_enter(state)

    def command(self, name: str) -> str:
        """Run a PackML command; the wait state it ends in (StateError if refused)."""
        if name not in TRANSITIONS:
            raise StateError(f"no PackML command {name!r} (commands: {', '.join(COMMANDS)})")
        accepted, acting, end = TRANSITIONS[name]
        if self.state not in accepted:
            raise StateError(f"{name} is not accepted in state {self.state} (only in {', '.join(accepted)})")
        self._enter(acting)
        if acting == "Resetting" and self.on_reset is not None:
            self.on_reset()
        self._enter(end)
        return end

    def check_running(self) -> None:
        """StateError unless an elementary operation may run now."""
        if self.state not in RUNNING:
            hint = {"Held": "Unhold", "Suspended": "Unsuspend", "Idle": "Start"}.get(self.state)
            raise StateError(f"the cell is {self.state}; elementary operations run in Execute"
                             + (f" ({hint} first)" if hint else ""))

    def operation_ran(self, completed: bool, missing_input: bool, product_done: bool) -> None:
        """After an elementary operation: Held on an internal failure,
        Suspended on a missing input, Complete when the product is done."""
        if self.state == "Complete":
            self._enter("Execute")
        if not completed:
            self._enter("Suspending" if missing_input else "Holding")
            self._enter("Suspended" if missing_input else "Held")
        elif product_done:
            self._enter("Completing")
            self._enter("Complete")
