"""mas_perception_msgs: perceived objects and people."""

from fakemsg import message
from geometry_msgs.msg import PoseStamped

Object = message("mas_perception_msgs/Object", name="", category="", pose=PoseStamped, probability=0.0)
Person = message("mas_perception_msgs/Person", name="", identity="", pose=PoseStamped, gender="", age="")
