"""Simulated robot behaviours: failures and retries are driven by constructor arguments."""

import threading


class SimulatedAction:
    """An action that takes time, may fail, retries and can be preempted.

    Arguments (from the spec or ``smdl run --set STATE.ARGUMENT=VALUE``):
    ``duration_s`` time one attempt takes, ``failures`` attempts that fail before one
    succeeds, ``number_of_retries`` failures allowed before giving up.
    """

    def __init__(self, duration_s=0.2, failures=0, number_of_retries=3, **kwargs):
        self.duration_s = float(duration_s)
        self.failures = int(failures)
        self.number_of_retries = int(number_of_retries)
        self.sm_id = kwargs.get("sm_id", "")
        self.state_name = kwargs.get("state_name", "")
        self.attempts = 0  # kept across re-entries: the machine reuses the instance
        self._stop = threading.Event()

    def execute(self, userdata):
        self.attempts += 1
        if self._stop.wait(self.duration_s):
            return "failed"
        log = userdata.get("log", [])
        if self.attempts <= self.failures:
            log.append(f"{self.state_name}: attempt {self.attempts} failed")
            userdata["log"] = log
            if self.attempts > self.number_of_retries:
                return "failed_after_retrying"
            return "failed"
        log.append(f"{self.state_name}: succeeded after {self.attempts} attempt(s)")
        userdata["log"] = log
        self.attempts = 0
        return self.succeed(userdata)

    def succeed(self, userdata):
        return "succeeded"

    def request_preempt(self):
        self._stop.set()

    def preempt_requested(self):
        return self._stop.is_set()

    def service_preempt(self):
        self._stop.clear()


class MoveBase(SimulatedAction):
    def __init__(self, destination_locations=(), **kwargs):
        super().__init__(**kwargs)
        self.destination_locations = list(destination_locations)

    def succeed(self, userdata):
        userdata["robot_at"] = self.destination_locations[-1] if self.destination_locations else None
        return "succeeded"


class PerceivePlanes(SimulatedAction):
    def __init__(self, plane_prefix="table", objects=("cup",), **kwargs):
        super().__init__(**kwargs)
        self.plane_prefix = plane_prefix
        self.objects = list(objects)

    def succeed(self, userdata):
        userdata["objects"] = [f"{self.plane_prefix}/{name}" for name in self.objects]
        return "succeeded"


class PickClosestFromSurface(SimulatedAction):
    """Picks the first perceived object; asks for a new scan when none is known."""

    def __init__(self, picking_surface_prefix="table", **kwargs):
        super().__init__(**kwargs)
        self.picking_surface_prefix = picking_surface_prefix

    def execute(self, userdata):
        if not userdata.get("objects"):
            return "find_objects_before_picking"
        return super().execute(userdata)

    def succeed(self, userdata):
        userdata["holding"] = userdata["objects"].pop(0)
        return "succeeded"


class Place(SimulatedAction):
    def __init__(self, placing_surface_prefix="table", **kwargs):
        super().__init__(**kwargs)
        self.placing_surface_prefix = placing_surface_prefix

    def succeed(self, userdata):
        userdata["placed"] = userdata.get("holding")
        userdata["holding"] = None
        return "succeeded"
