"""A state module whose import fails, as a module with a missing dependency does."""

raise ImportError("simulated missing dependency `rospy`")
