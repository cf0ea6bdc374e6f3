"""A base class that passes its subclasses' outcomes on, as mas' `ScenarioStateBase` does."""

import smdl


class RobotState(smdl.State):
    def __init__(self, action_name, outcomes, save_sm_state=False, **kwargs):
        super().__init__(outcomes=outcomes, **kwargs)
        self.action_name = action_name
        self.save_sm_state = save_sm_state
