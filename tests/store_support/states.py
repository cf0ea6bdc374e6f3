"""Deterministic fake states for the run store's tests: no sleeps, no clocks."""

import os


class Count:
    """Adds one to userdata ``n``; ``again`` until ``n`` is a multiple of ``every``, then ``next``."""

    def __init__(self, every=3, **kwargs):
        self.every = every

    def execute(self, userdata):
        userdata["n"] = userdata["n"] + 1 if "n" in userdata else 1
        userdata["seen"] = [*userdata["seen"], userdata["n"]] if "seen" in userdata else [userdata["n"]]
        return "again" if userdata["n"] % self.every else "next"


class Gate:
    """Says it is running on the ``signal`` FIFO, then blocks reading the ``wait`` FIFO (none: goes on)."""

    def __init__(self, signal="", wait="", **kwargs):
        self.signal = signal
        self.wait = wait

    def execute(self, userdata):
        if self.signal:
            with open(self.signal, "w") as pipe:
                pipe.write(f"in {userdata['n']}\n")
        if self.wait:
            with open(self.wait) as pipe:
                pipe.read()
        return "next"


class Unstorable:
    """Leaves a value JSON cannot hold in userdata."""

    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        userdata["handle"] = object()
        userdata["ok"] = 1
        return "next"


def fifo(path):
    os.mkfifo(path)
    return str(path)


class Tick:
    """A concurrence's other branch: adds one to userdata ``ticks``."""

    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        userdata["ticks"] = userdata["ticks"] + 1 if "ticks" in userdata else 1
        return "next"


class SaverBase:
    """Stands in for mas_execution_manager's ScenarioStateBase: ``save_current_state()`` writes
    into the knowledge base (here a list), ``save_sm_state`` comes from the constructor."""

    saved: list = []

    def __init__(self, save_sm_state=False, **kwargs):
        self.save_sm_state = save_sm_state
        self.state_name = kwargs.get("state_name", "")

    def save_current_state(self):
        SaverBase.saved.append(self.state_name)


class Saver(SaverBase):
    """Marks userdata, saves the state when asked to (as mas' behaviours do), then says so on the
    ``signal`` FIFO and blocks on the ``wait`` FIFO like :class:`Gate`."""

    def __init__(self, signal="", wait="", save_sm_state=False, **kwargs):  # as mas' behaviours take it
        super().__init__(save_sm_state=save_sm_state, **kwargs)
        self.gate = Gate(signal, wait)

    def execute(self, userdata):
        userdata["marked"] = userdata["marked"] + 1 if "marked" in userdata else 1
        if self.save_sm_state:
            self.save_current_state()
        userdata["after_save"] = True
        return self.gate.execute(userdata)
