"""Stub of the ROS package `rosplan_dispatch_msgs` (messages in `rosplan_dispatch_msgs.msg`)."""
