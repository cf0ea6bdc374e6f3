"""Stub of ``tf``: a listener whose frames all coincide (poses keep their coordinates)."""

import copy

from fakemsg import Time


class TransformListener:
    def __init__(self, *args, **kwargs):
        pass

    def waitForTransform(self, target_frame, source_frame, time, timeout):
        return None

    def getLatestCommonTime(self, source_frame, target_frame):
        return Time()

    def lookupTransform(self, target_frame, source_frame, time):
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)

    def transformPose(self, target_frame, pose):
        moved = copy.deepcopy(pose)
        moved.header.frame_id = target_frame
        return moved
