"""Stub of ``actionlib``: a SimpleActionClient answered by the fake robot, a SimpleActionServer.

Goals go to the fake robot of :mod:`fakeros` (it answers by action type, whatever the
server's name, except for the servers named in ``FAKEROS_SILENT``). Waiting pumps the
world's clock, so the robot's scheduled answers arrive while a state waits.
"""

import fakeros
from actionlib_msgs.msg import GoalStatus

_world = fakeros.world


class SimpleGoalState:
    PENDING = 0
    ACTIVE = 1
    DONE = 2


def _seconds(timeout):
    if timeout is None:
        return 0.0
    return timeout.to_sec() if hasattr(timeout, "to_sec") else float(timeout)


class GoalHandle:
    """One goal: its status, result and callbacks, driven by the robot."""

    def __init__(self, client, goal, done_cb, active_cb, feedback_cb):
        self.client = client
        self.goal = goal
        self.done_cb = done_cb
        self.active_cb = active_cb
        self.feedback_cb = feedback_cb
        self.status = GoalStatus.PENDING
        self.result = None
        self.text = ""

    @property
    def done(self):
        return self.status in (
            GoalStatus.PREEMPTED, GoalStatus.SUCCEEDED, GoalStatus.ABORTED,
            GoalStatus.REJECTED, GoalStatus.RECALLED, GoalStatus.LOST,
        )

    def activate(self):
        if self.status == GoalStatus.PENDING:
            self.status = GoalStatus.ACTIVE
            if self.active_cb is not None:
                self.active_cb()

    def feedback(self, feedback):
        """Publish ``feedback`` as the action server would (``<server>/feedback``) and call back."""
        if self.done:
            return
        spec = self.client.action_spec
        envelope = spec._action_feedback_class(status=GoalStatus(status=self.status), feedback=feedback)
        _world.bus.publish(self.client.server_name + "/feedback", envelope)
        if self.feedback_cb is not None and self.client.current is self:
            self.feedback_cb(feedback)

    def finish(self, status, result, text=""):
        if self.done:
            return
        self.status = status
        self.result = result
        self.text = text
        if self.done_cb is not None and self.client.current is self:
            self.done_cb(status, result)


class SimpleActionClient:
    def __init__(self, ns, ActionSpec):
        self.server_name = ns
        self.action_spec = ActionSpec
        self.current = None

    def wait_for_server(self, timeout=None):
        """True when the fake robot serves this action (it does not come up later)."""
        _world.clock.sleep(0.0)
        served = _world.robot_for().serves(self.server_name, self.action_spec)
        if not served and _seconds(timeout) == 0.0:
            raise RuntimeError(f"fakeros: no fake action server `{self.server_name}`: waiting forever")
        if not served:
            _world.clock.sleep(_seconds(timeout))
        return served

    def send_goal(self, goal, done_cb=None, active_cb=None, feedback_cb=None):
        handle = GoalHandle(self, goal, done_cb, active_cb, feedback_cb)
        self.current = handle
        _world.robot_for().accept(self.server_name, self.action_spec, goal, handle)

    def send_goal_and_wait(self, goal, execute_timeout=None, preempt_timeout=None):
        self.send_goal(goal)
        if not self.wait_for_result(execute_timeout):
            self.cancel_goal()
            self.wait_for_result(preempt_timeout)
        return self.get_state()

    def wait_for_result(self, timeout=None):
        if self.current is None:
            return False
        limit = _seconds(timeout)
        waited = 0.0
        while not self.current.done:
            if limit and waited >= limit:
                return False
            _world.clock.sleep(0.01)
            waited += 0.01
        return True

    def get_result(self):
        return None if self.current is None else self.current.result

    def get_state(self):
        return GoalStatus.LOST if self.current is None else self.current.status

    def get_goal_status_text(self):
        return "" if self.current is None else self.current.text

    def simple_state(self):
        if self.current is None or self.current.done:
            return SimpleGoalState.DONE
        return SimpleGoalState.ACTIVE if self.current.status == GoalStatus.ACTIVE else SimpleGoalState.PENDING

    def cancel_goal(self):
        if self.current is not None:
            _world.robot_for().cancel(self.current)

    def cancel_all_goals(self):
        self.cancel_goal()

    def cancel_goals_at_and_before_time(self, time):
        self.cancel_goal()

    def stop_tracking_goal(self):
        self.current = None


class SimpleActionServer:
    """A server whose goals a test hands in with :meth:`give_goal` (runs ``execute_cb`` inline)."""

    def __init__(self, name, ActionSpec, execute_cb=None, auto_start=True):
        self.action_server_name = name
        self.action_spec = ActionSpec
        self.execute_cb = execute_cb
        self.started = auto_start
        self.preempt_requested = False
        self.active = False
        self.outcome = None
        self.feedback = []

    def start(self):
        self.started = True

    def give_goal(self, goal):
        self.active, self.preempt_requested, self.outcome = True, False, None
        if self.execute_cb is not None:
            self.execute_cb(goal)
        return self.outcome

    def is_preempt_requested(self):
        return self.preempt_requested

    def is_active(self):
        return self.active

    def is_new_goal_available(self):
        return False

    def publish_feedback(self, feedback):
        self.feedback.append(feedback)

    def _end(self, status, result, text):
        self.active = False
        self.outcome = (status, result, text)

    def set_succeeded(self, result=None, text=""):
        self._end(GoalStatus.SUCCEEDED, result, text)

    def set_aborted(self, result=None, text=""):
        self._end(GoalStatus.ABORTED, result, text)

    def set_preempted(self, result=None, text=""):
        self._end(GoalStatus.PREEMPTED, result, text)


__all__ = ["GoalStatus", "SimpleActionClient", "SimpleActionServer", "SimpleGoalState"]
