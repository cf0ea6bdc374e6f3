"""Stub of the ROS package `mdr_monitoring_msgs` (messages in `mdr_monitoring_msgs.msg`)."""
