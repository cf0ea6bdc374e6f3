"""mdr_move_base_action: the move-base action (the mas MoveBase state waits for its server)."""

from fakemsg import action, message
from geometry_msgs.msg import PoseStamped

MoveBaseGoal = message(
    "mdr_move_base_action/MoveBaseGoal",
    constants={"NAMED_TARGET": 1, "POSE": 2},
    goal_type=0, destination_location="", pose=PoseStamped,
)
MoveBaseResult = message("mdr_move_base_action/MoveBaseResult", success=False)
MoveBaseFeedback = message("mdr_move_base_action/MoveBaseFeedback", current_state="", message="")
MoveBaseAction, MoveBaseActionGoal, MoveBaseActionResult, MoveBaseActionFeedback = action(
    "mdr_move_base_action/MoveBase", MoveBaseGoal, MoveBaseResult, MoveBaseFeedback
)
