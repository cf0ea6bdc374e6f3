"""A state that shows what it was built with: for the tests of parameters reaching leaves."""


class Records:
    """Writes its constructor arguments into userdata under ``key``, then returns ``outcome``."""

    def __init__(self, key, outcome="done", **arguments):
        self.key = key
        self.outcome = outcome
        self.arguments = {name: value for name, value in arguments.items() if name not in ("sm_id", "state_name")}

    def execute(self, userdata):
        userdata[self.key] = self.arguments
        return self.outcome
