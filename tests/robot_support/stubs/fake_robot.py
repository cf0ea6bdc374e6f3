"""The fake robot: answers action goals and rosplan dispatches the way the real classes expect.

ROPOD commands send a goal and wait until a progress message on ``<server>/feedback``
carries the status code that means success, then take the goal's result; the robot
publishes exactly that, then finishes the goal. mas scenario states publish an
``ActionDispatch`` and wait for an ``ActionFeedback`` naming their action; the robot
acts on a small world model (robot location, objects on surfaces, the gripper) and
answers ``action achieved`` or ``action failed``.

``FAKEROS_FAIL`` (comma-separated) names action servers, ROPOD action types (``DOCK``,
``GOTO``, ``ENTER_ELEVATOR``...) or rosplan action names (``place``) that fail.
Every answer comes :data:`STEP` seconds of the world's clock after the previous one.
"""

import os

import ropod_ros_msgs.msg as ropod
from actionlib_msgs.msg import GoalStatus
from diagnostic_msgs.msg import KeyValue
from geometry_msgs.msg import PoseStamped
from rosplan_dispatch_msgs.msg import ActionDispatch, ActionFeedback

STEP = 0.2
DISPATCH_TOPIC = "/kcl_rosplan/action_dispatch"
FEEDBACK_TOPIC = "/kcl_rosplan/action_feedback"

_ELEVATOR_FAILURES = {
    "WAIT_FOR_ELEVATOR": ropod.Status.WAITING_FOR_ELEVATOR_FAILED,
    "ENTER_ELEVATOR": ropod.Status.ELEVATOR_ENTERING_FAILED,
    "EXIT_ELEVATOR": ropod.Status.ELEVATOR_EXITING_FAILED,
    "RIDE_ELEVATOR": ropod.Status.ELEVATOR_RIDE_TIMEOUT,
}


class WorldModel:
    """What the robot knows and what is true: one and the same here."""

    def __init__(self):
        self.robot_name = "frank"
        self.robot_location = "start"
        self.surfaces = {"table": ["mug", "cup"], "shelf": []}
        self.poses = {"mug": _pose(1.0, 0.0, 0.8), "cup": _pose(0.5, 0.2, 0.8)}
        self.perceived = {}
        self.gripper = None
        self.instances = {}
        self.facts = []

    def surface_named(self, prefix):
        return next((name for name in self.surfaces if name.startswith(str(prefix))), str(prefix))


def _pose(x, y, z):
    pose = PoseStamped()
    pose.header.frame_id = "map"
    pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = x, y, z
    pose.pose.orientation.w = 1.0
    return pose


class Robot:
    def __init__(self, world):
        self.world = world
        self.model = WorldModel()
        self.failing = {name for name in os.environ.get("FAKEROS_FAIL", "").split(",") if name}
        self.goals = []  # (server name, action type name, goal), in the order sent
        self.dispatched = []  # ActionDispatch messages received
        self.handlers = {
            "ropod_ros_msgs/DockAction": self._dock,
            "ropod_ros_msgs/GoToAction": self._go_to,
            "ropod_ros_msgs/NavElevatorAction": self._elevator,
            "ropod_ros_msgs/GetPathPlanAction": self._path_plan,
            "mdr_move_base_action/MoveBaseAction": self._move_base,
        }
        import rospy

        self._feedback = rospy.Publisher(FEEDBACK_TOPIC, ActionFeedback, queue_size=10)
        self._dispatch = rospy.Subscriber(DISPATCH_TOPIC, ActionDispatch, self._on_dispatch)

    # -- actions ---------------------------------------------------------------------------
    def serves(self, server_name, spec):
        return spec._type in self.handlers

    def accept(self, server_name, spec, goal, handle):
        self.goals.append((server_name, spec._type, goal))
        later = self.world.clock.call_later
        later(0.0, handle.activate)
        if server_name in self.world.silent or spec._type not in self.handlers:
            return
        self.handlers[spec._type](server_name, goal, handle)

    def cancel(self, handle):
        result = handle.client.action_spec._result_class()
        if "success" in result.__slots__:
            result.success = False
        self.world.clock.call_later(0.05, handle.finish, GoalStatus.PREEMPTED, result, "cancelled")

    def _fails(self, *names):
        return any(name in self.failing for name in names)

    def _end(self, handle, when, ok, result):
        status = GoalStatus.SUCCEEDED if ok else GoalStatus.ABORTED
        self.world.clock.call_later(when, handle.finish, status, result)

    def _dock(self, server, goal, handle):
        kind = goal.action.type
        ok = not self._fails(server, kind)
        if kind == "UNDOCK":
            code = ropod.Status.UNDOCKING_SEQUENCE_SUCCEEDED if ok else ropod.Status.UNDOCKING_SEQUENCE_FAILED
        else:
            code = ropod.Status.DOCKING_SEQUENCE_SUCCEEDED if ok else ropod.Status.DOCKING_SEQUENCE_FAILED
        status = ropod.Status(module_code=ropod.Status.MOBIDIK_COLLECTION, status_code=code)
        progress = ropod.TaskProgressDOCK(action_id=goal.action.action_id, action_type=kind, status=status)
        self.world.clock.call_later(2 * STEP, handle.feedback, ropod.DockFeedback(feedback=progress))
        self._end(handle, 3 * STEP, ok, ropod.DockResult(success=ok))

    def _go_to(self, server, goal, handle):
        ok = not self._fails(server, goal.action.type)
        areas = goal.action.areas
        total = len(areas)
        for number, area in enumerate(areas, 1):
            code = ropod.Status.GOAL_REACHED if ok else ropod.Status.GOAL_NOT_REACHED
            progress = ropod.TaskProgressGOTO(
                action_type="GOTO", area_name=area.name, status=ropod.Status(status_code=code),
                sequenceNumber=number, totalNumber=total,
            )
            self.world.clock.call_later(STEP * number, handle.feedback, ropod.GoToFeedback(feedback=progress))
            if not ok:
                break
        self._end(handle, STEP * (total + 1), ok, ropod.GoToResult(success=ok))

    def _elevator(self, server, goal, handle):
        kind = goal.action.type
        ok = not self._fails(server, kind)
        code = ropod.Status.GOAL_REACHED if ok else _ELEVATOR_FAILURES.get(kind, ropod.Status.GOAL_NOT_REACHED)
        progress = ropod.TaskProgressELEVATOR(action_type=kind, status=ropod.Status(status_code=code))
        self.world.clock.call_later(2 * STEP, handle.feedback, ropod.NavElevatorFeedback(feedback=progress))
        self._end(handle, 3 * STEP, ok, ropod.NavElevatorResult(success=ok))

    def _path_plan(self, server, goal, handle):
        ok = not self._fails(server, "GET_PATH_PLAN")
        plan = ropod.PathPlan()
        for number, (area, sub_area) in enumerate(
            [(goal.start_area, goal.start_sub_area), (goal.destination_area, goal.destination_sub_area)], 1
        ):
            plan.areas.append(ropod.Area(
                id=str(number), name=area, type="corridor", floor_number=goal.start_floor,
                sub_areas=[ropod.SubArea(id=str(10 + number), name=sub_area)],
            ))
        self._end(handle, STEP, ok, ropod.GetPathPlanResult(path_plan=plan) if ok else None)

    def _move_base(self, server, goal, handle):
        ok = not self._fails(server, "move_base")
        from mdr_move_base_action.msg import MoveBaseResult

        if ok:
            self.model.robot_location = goal.destination_location
        self._end(handle, STEP, ok, MoveBaseResult(success=ok))

    # -- rosplan dispatch ----------------------------------------------------------------
    def _on_dispatch(self, message):
        self.dispatched.append(message)
        parameters = {pair.key: pair.value for pair in message.parameters}
        ok = not self._fails(message.name) and self._act(message.name, parameters)
        answer = ActionFeedback(
            action_id=message.action_id, plan_id=message.plan_id,
            status="action achieved" if ok else "action failed",
            information=[KeyValue(key="action_name", value=message.name)],
        )
        self.world.clock.call_later(STEP, self._feedback.publish, answer)

    def _act(self, name, parameters):
        model = self.model
        if name == "move_base":
            model.robot_location = parameters.get("to", model.robot_location)
            return True
        if name == "perceive_plane":
            prefix = str(parameters.get("plane", ""))
            for surface, objects in model.surfaces.items():
                if surface.startswith(prefix):
                    model.perceived[surface] = list(objects)
            return True
        if name == "pickup":
            obj, plane = parameters.get("obj"), parameters.get("plane")
            if model.gripper is not None or obj not in model.surfaces.get(plane, []):
                return False
            model.surfaces[plane].remove(obj)
            if obj in model.perceived.get(plane, []):
                model.perceived[plane].remove(obj)
            model.gripper = obj
            return True
        if name == "place":
            obj, plane = parameters.get("obj"), parameters.get("plane")
            if model.gripper != obj:
                return False
            model.surfaces.setdefault(plane, []).append(obj)
            model.gripper = None
            return True
        return True
