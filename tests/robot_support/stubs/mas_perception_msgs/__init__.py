"""Stub of the ROS package `mas_perception_msgs` (messages in `mas_perception_msgs.msg`)."""
