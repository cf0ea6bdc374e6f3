"""Stub of the ROS package `mdr_move_base_action` (messages in `mdr_move_base_action.msg`)."""
