"""State classes written the ways the teams wrote theirs, for the run-context tests.

Each records what its constructor was given, so tests can see how smdl filled it.
"""

import smdl


class Ropod:
    """ROPOD's convention: ``Cls(name, experiment_server, **kwargs)``."""

    def __init__(self, name, experiment_server, **kwargs):
        self.name = name
        self.experiment_server = experiment_server
        self.kwargs = kwargs

    def execute(self, userdata):
        self.experiment_server.publish_feedback({"command_name": self.name, "state": "FINISHED"})
        userdata["made"] = [self.name, sorted(self.kwargs)]
        return "done"


class Mas:
    """mas' convention: ``Cls(save_sm_state=False, **kwargs)``, reading ``sm_id``/``state_name`` from kwargs."""

    def __init__(self, save_sm_state=True, **kwargs):
        self.save_sm_state = save_sm_state
        self.sm_id = kwargs.get("sm_id", "")
        self.state_name = kwargs.get("state_name", "")

    def execute(self, userdata):
        userdata["made"] = [self.save_sm_state, self.sm_id, self.state_name]
        return "done"


class NeedsRobot:
    """A parameter only the user's run context can fill."""

    def __init__(self, robot, speed=1.0):
        self.robot = robot
        self.speed = speed

    def execute(self, userdata):
        userdata["made"] = [self.robot, self.speed]
        return "done"


class PositionalOnly:
    def __init__(self, name, /, experiment_server):
        self.name = name

    def execute(self, userdata):
        userdata["made"] = self.name
        return "done"


class Keys:
    """Declares userdata keys the SMACH way (``get_registered_*``), without SMACH."""

    def __init__(self, inputs=(), outputs=(), reads=(), writes=None, outcomes=("done",), **kwargs):
        self.inputs, self.outputs = tuple(inputs), tuple(outputs)
        self.reads, self.writes = tuple(reads), dict(writes or {})
        self.outcomes = tuple(outcomes)

    def get_registered_input_keys(self):
        return self.inputs

    def get_registered_output_keys(self):
        return self.outputs

    def get_registered_outcomes(self):
        return self.outcomes

    def execute(self, userdata):
        self.seen = {key: getattr(userdata, key) for key in self.reads}
        for key, value in self.writes.items():
            setattr(userdata, key, value)
        return "done"


class ViewUser:
    """Uses every part of the SMACH userdata interface."""

    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        userdata["report"] = {
            "keys": sorted(userdata.keys()), "has_a": "a" in userdata, "has_z": "z" in userdata,
            "get": userdata.get("missing", "default"), "item": userdata["a"], "attribute": userdata.a,
        }
        userdata.b = 2
        return "done"


class Declared(smdl.State):
    """Outcomes declared on the class of an ``smdl.State`` subclass."""

    outcomes = ("done", "failed")
    built = 0

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        type(self).built += 1

    def execute(self, userdata):
        return "done"


class Preemptible:
    """Returns ``preempted`` when asked to stop (a SMACH state's habit)."""

    def __init__(self, **kwargs):
        self.asked = False

    def request_preempt(self):
        self.asked = True

    def service_preempt(self):
        self.asked = False

    def preempt_requested(self):
        return self.asked

    def execute(self, userdata):
        import time

        deadline = time.monotonic() + 5
        while not self.asked and time.monotonic() < deadline:
            time.sleep(0.005)
        return "preempted" if self.asked else "done"


class FailsToBuild:
    def __init__(self, **kwargs):
        raise RuntimeError("no gripper")

    def execute(self, userdata):
        return "done"


class InterruptedWhileBuilt:
    """A constructor interrupted by Ctrl-C (a ROPOD command sleeps in its constructor)."""

    def __init__(self, **kwargs):
        raise KeyboardInterrupt

    def execute(self, userdata):
        return "done"
