"""Stub of the ROS package `geometry_msgs` (messages in `geometry_msgs.msg`)."""
