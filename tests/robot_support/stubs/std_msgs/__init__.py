"""Stub of the ROS package `std_msgs` (messages in `std_msgs.msg`)."""
