"""ropod_ros_msgs: the messages the ROPOD commands build, send and read.

Field names are those the commands use. The numeric values of ``Status``'s codes are
the stub's own (only their distinctness matters to the commands, which compare them
with the constants); ``ExecuteExperimentFeedback`` states are readable strings so that
monitoring events show them plainly.
"""

from fakemsg import Time, action, message

Status = message(
    "ropod_ros_msgs/Status",
    constants={
        # module codes
        "ROUTE_NAVIGATION": 1, "MOBIDIK_COLLECTION": 2, "ELEVATOR_ACTION": 3,
        # status codes
        "GOAL_REACHED": 10, "GOAL_NOT_REACHED": 11,
        "DOCKING_SEQUENCE_SUCCEEDED": 20, "DOCKING_SEQUENCE_FAILED": 21,
        "UNDOCKING_SEQUENCE_SUCCEEDED": 22, "UNDOCKING_SEQUENCE_FAILED": 23,
        "WAITING_FOR_ELEVATOR_FAILED": 30, "ELEVATOR_ENTERING_FAILED": 31,
        "ELEVATOR_EXITING_FAILED": 32, "ELEVATOR_RIDE_TIMEOUT": 33, "ELEVATOR_RIDE_MAP_CHANGE_FAILURE": 34,
    },
    domain=0, module_code=0, status_code=0,
)
SubArea = message("ropod_ros_msgs/SubArea", id="", name="", type="", floor_number=0, capacity=0)
Area = message("ropod_ros_msgs/Area", id="", name="", type="", floor_number=0, sub_areas=list)
Elevator = message("ropod_ros_msgs/Elevator", elevator_id=0, door_id=0)
Action = message(
    "ropod_ros_msgs/Action",
    action_id="", type="", areas=list, sub_areas=list, start_floor=0, goal_floor=0, elevator=Elevator,
)
PathPlan = message("ropod_ros_msgs/PathPlan", areas=list)
ExecuteExperimentFeedback = message(
    "ropod_ros_msgs/ExecuteExperimentFeedback",
    constants={"ONGOING": "ONGOING", "FINISHED": "FINISHED", "FAILED": "FAILED"},
    command_name="", state="", stamp=Time,
)

# Progress messages: what the command callbacks find in `msg.feedback.feedback`
TaskProgressDOCK = message("ropod_ros_msgs/TaskProgressDOCK", action_id="", action_type="", status=Status)
TaskProgressGOTO = message(
    "ropod_ros_msgs/TaskProgressGOTO",
    action_id="", action_type="", area_name="", status=Status, sequenceNumber=0, totalNumber=0,
)
TaskProgressELEVATOR = message(
    "ropod_ros_msgs/TaskProgressELEVATOR", action_id="", action_type="", status=Status,
)

DockGoal = message("ropod_ros_msgs/DockGoal", action=Action, load_type="", load_id="")
DockResult = message("ropod_ros_msgs/DockResult", success=False)
DockFeedback = message("ropod_ros_msgs/DockFeedback", feedback=TaskProgressDOCK)
DockAction, DockActionGoal, DockActionResult, DockActionFeedback = action(
    "ropod_ros_msgs/Dock", DockGoal, DockResult, DockFeedback
)

GoToGoal = message("ropod_ros_msgs/GoToGoal", action=Action)
GoToResult = message("ropod_ros_msgs/GoToResult", success=False)
GoToFeedback = message("ropod_ros_msgs/GoToFeedback", feedback=TaskProgressGOTO)
GoToAction, GoToActionGoal, GoToActionResult, GoToActionFeedback = action(
    "ropod_ros_msgs/GoTo", GoToGoal, GoToResult, GoToFeedback
)

NavElevatorGoal = message("ropod_ros_msgs/NavElevatorGoal", action=Action)
NavElevatorResult = message("ropod_ros_msgs/NavElevatorResult", success=False)
NavElevatorFeedback = message("ropod_ros_msgs/NavElevatorFeedback", feedback=TaskProgressELEVATOR)
NavElevatorAction, NavElevatorActionGoal, NavElevatorActionResult, NavElevatorActionFeedback = action(
    "ropod_ros_msgs/NavElevator", NavElevatorGoal, NavElevatorResult, NavElevatorFeedback
)

GetPathPlanGoal = message(
    "ropod_ros_msgs/GetPathPlanGoal",
    start_floor=0, start_area="", start_sub_area="",
    destination_floor=0, destination_area="", destination_sub_area="",
)
GetPathPlanResult = message("ropod_ros_msgs/GetPathPlanResult", path_plan=PathPlan)
GetPathPlanFeedback = message("ropod_ros_msgs/GetPathPlanFeedback", status=Status)
GetPathPlanAction, GetPathPlanActionGoal, GetPathPlanActionResult, GetPathPlanActionFeedback = action(
    "ropod_ros_msgs/GetPathPlan", GetPathPlanGoal, GetPathPlanResult, GetPathPlanFeedback
)
