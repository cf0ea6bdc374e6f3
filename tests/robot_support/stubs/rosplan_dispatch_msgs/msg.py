"""rosplan_dispatch_msgs: how mas scenario states ask for an action and hear how it went."""

from fakemsg import message

ActionDispatch = message(
    "rosplan_dispatch_msgs/ActionDispatch",
    action_id=0, plan_id=0, name="", parameters=list, duration=0.0, dispatch_time=0.0,
)
ActionFeedback = message(
    "rosplan_dispatch_msgs/ActionFeedback", action_id=0, plan_id=0, status="", information=list,
)
