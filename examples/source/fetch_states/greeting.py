"""A state with a bug: `execute` can return an outcome it never declares."""

import smdl


class Greet(smdl.State):
    def __init__(self, **kwargs):
        super().__init__(outcomes=["done"], **kwargs)
        self.patience = kwargs.get("patience", 3)

    def execute(self, userdata):
        if self.patience <= 0:
            return "timeout"
        return "done"
