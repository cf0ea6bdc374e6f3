"""Stub of the ROS package `actionlib_msgs` (messages in `actionlib_msgs.msg`)."""
