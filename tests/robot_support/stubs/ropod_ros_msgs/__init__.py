"""Stub of the ROS package `ropod_ros_msgs` (messages in `ropod_ros_msgs.msg`)."""
