"""Picking and placing."""

import smdl
from fetch_states.base import RobotState


class Pick(RobotState):
    def __init__(self, save_sm_state=False, **kwargs):
        super().__init__(
            "pick",
            outcomes=["succeeded", "failed", "failed_after_retrying"],
            save_sm_state=save_sm_state,
            **kwargs,
        )
        self.number_of_retries = kwargs.get("number_of_retries", 2)
        self.failures = 0

    def execute(self, userdata):
        if userdata.location != "table":
            return "failed_after_retrying"
        if self.failures < self.number_of_retries and self.preempt_requested():
            self.failures += 1
            return "failed"
        userdata.holding = "cup"
        return "succeeded"


class Place(smdl.State):
    outcomes = ("succeeded", "failed")

    def __init__(self, surface, sm_id="", state_name=""):
        super().__init__(sm_id=sm_id, state_name=state_name)
        self.surface = surface

    def execute(self, userdata):
        print(f"placing {userdata.holding} on {self.surface}")
        return "succeeded"
