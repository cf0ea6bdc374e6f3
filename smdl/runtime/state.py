"""The optional base class of states: declared outcomes and SMACH-style preemption."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class State:
    """A state of a machine; subclasses implement :meth:`execute`.

    Any object with ``execute(userdata) -> str`` is a state; this base class only adds
    ``outcomes`` (a declaration later checks can read) and the preemption calls. A long
    state should look at :meth:`preempt_requested` and return early when it turns true.
    """

    outcomes: tuple[str, ...] = ()
    _smdl_state = True  # lets the runtime read ``outcomes`` on the class before building it

    def __init__(self, outcomes: Iterable[str] | None = None, **kwargs: Any) -> None:
        if outcomes is not None:
            self.outcomes = tuple(outcomes)
        self.sm_id = kwargs.get("sm_id", "")
        self.state_name = kwargs.get("state_name", "")
        self._preempt_requested = False

    def get_registered_outcomes(self) -> tuple[str, ...]:
        """The declared outcomes, as SMACH asks for them (checked against the transitions)."""
        return tuple(self.outcomes)

    def execute(self, userdata: Any) -> str:
        raise NotImplementedError(f"{type(self).__name__}.execute(userdata) is not written")

    def request_preempt(self) -> None:
        """Ask the state to stop (called by the machine, from any thread)."""
        self._preempt_requested = True

    def preempt_requested(self) -> bool:
        return self._preempt_requested

    def service_preempt(self) -> None:
        """Clear the request (the machine does it when the preempted run ends)."""
        self._preempt_requested = False
