"""Test support for running the teams' real state classes: ROS stubs, a fake robot, fixtures.

``stubs/`` is a folder of importable stand-ins for the ROS modules the real classes
import (``rospy``, ``actionlib``, message packages, the mas knowledge base); it is put
on the path only for the tests that ask for it (see :mod:`robot_support.fixtures`).
"""
