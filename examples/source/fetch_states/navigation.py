"""Driving somewhere."""

from fetch_states.base import RobotState

__all__ = ["GoTo"]


class GoTo(RobotState):
    def __init__(self, save_sm_state=False, **kwargs):
        super().__init__("go_to", outcomes=["arrived", "failed"], save_sm_state=save_sm_state, **kwargs)
        self.destination = kwargs.get("destination", "home")
        self.timeout_s = kwargs.get("timeout_s", 60.0)

    def execute(self, userdata):
        if self.preempt_requested():
            return "failed"
        userdata.location = self.destination
        return "arrived"
