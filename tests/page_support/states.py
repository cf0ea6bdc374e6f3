"""A state that runs until the test opens its gate: a file named after the state in ``$SMDL_GATES``.

So a test decides when each step of a real ``smdl run`` ends, and checks the page in between.
"""

from __future__ import annotations

import os
import time


class Gate:
    def __init__(self, name: str = "", state_name: str = "", **kwargs) -> None:
        self.name = name or state_name

    def execute(self, userdata) -> str:
        gate = os.path.join(os.environ["SMDL_GATES"], self.name)
        deadline = time.monotonic() + 300  # a test that died never leaves a run behind for long
        while not os.path.exists(gate) and time.monotonic() < deadline:
            time.sleep(0.05)
        return "next"
