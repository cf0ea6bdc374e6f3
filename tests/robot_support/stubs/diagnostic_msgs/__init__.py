"""Stub of the ROS package `diagnostic_msgs` (messages in `diagnostic_msgs.msg`)."""
