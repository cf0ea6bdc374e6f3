"""State classes that misbehave in each of the ways a run must survive."""

import threading
from pathlib import Path


def _mark(marker):
    """Create the file ``marker`` (when given): tells a test in another process that a state runs."""
    if marker:
        Path(marker).write_text("running", encoding="utf-8")


class Returns:
    """Returns ``outcome`` and records the constructor arguments it was given."""

    def __init__(self, outcome="done", **kwargs):
        self.outcome = outcome
        self.kwargs = dict(kwargs)
        self.entries = 0

    def execute(self, userdata):
        self.entries += 1
        userdata["seen"] = userdata.get("seen", []) + [self.kwargs.get("state_name")]
        return self.outcome


class NoKeywords:
    """A constructor that takes nothing: it must not be given ``sm_id`` or ``state_name``."""

    def __init__(self):
        self.made = True

    def execute(self, userdata):
        return "done"


class Raises:
    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        raise RuntimeError("gripper jammed")


class UnknownOutcome:
    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        return "no_such_outcome"


class NonString:
    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        return 42


class ReturnsNone:
    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        return None


class ConstructorRaises:
    def __init__(self, **kwargs):
        raise ValueError("no robot connected")

    def execute(self, userdata):  # pragma: no cover - never constructed
        return "done"


class SleepsUntilPreempted:
    """Waits (up to ``limit_s``) until asked to stop, then returns ``done``."""

    def __init__(self, limit_s=30.0, marker=None, **kwargs):
        self.limit_s = limit_s
        self.marker = marker
        self.stop = threading.Event()
        self.started = threading.Event()

    def execute(self, userdata):
        self.started.set()
        _mark(self.marker)
        userdata["was_preempted"] = self.stop.wait(self.limit_s)
        return "done"

    def request_preempt(self):
        self.stop.set()

    def preempt_requested(self):
        return self.stop.is_set()


class IgnoresPreemption:
    """Sleeps ``duration_s`` whatever happens (no ``request_preempt``)."""

    def __init__(self, duration_s=0.3, marker=None, **kwargs):
        self.duration_s = duration_s
        self.marker = marker
        self.started = threading.Event()

    def execute(self, userdata):
        self.started.set()
        _mark(self.marker)
        threading.Event().wait(self.duration_s)
        return "done"


class StoresUnserialisable:
    """Puts values JSON cannot hold into userdata."""

    def __init__(self, **kwargs):
        pass

    def execute(self, userdata):
        userdata["lock"] = threading.Lock()
        userdata["tags"] = {"a"}
        userdata.pose = object()
        return "done"


class LeavesThread:
    """Starts a thread that is not a daemon and runs for ``hold_s`` (an hour by default), then returns."""

    def __init__(self, hold_s=3600.0, **kwargs):
        self.hold_s = hold_s

    def execute(self, userdata):
        threading.Thread(target=threading.Event().wait, args=(self.hold_s,), name="left-running").start()
        return "done"
