"""Simulated states for the pick-and-place demo: no robot, no ROS, no smdl import.

Each state pretends to act for ``duration_s`` seconds, fails its first ``failures``
attempts and gives up (``failed_after_retrying``) once it has failed more than
``number_of_retries`` times, the way the original robot behaviours do.
"""
