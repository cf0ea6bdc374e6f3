"""actionlib_msgs: goal ids and statuses (the constants are those of ROS)."""

from fakemsg import Time, message

GoalID = message("actionlib_msgs/GoalID", stamp=Time, id="")
GoalStatus = message(
    "actionlib_msgs/GoalStatus",
    constants={
        "PENDING": 0, "ACTIVE": 1, "PREEMPTED": 2, "SUCCEEDED": 3, "ABORTED": 4, "REJECTED": 5,
        "PREEMPTING": 6, "RECALLING": 7, "RECALLED": 8, "LOST": 9,
    },
    goal_id=GoalID, status=0, text="",
)
GoalStatusArray = message("actionlib_msgs/GoalStatusArray", status_list=list)
