"""geometry_msgs messages used by the real classes."""

from fakemsg import message
from std_msgs.msg import Header

Vector3 = message("geometry_msgs/Vector3", x=0.0, y=0.0, z=0.0)
Point = message("geometry_msgs/Point", x=0.0, y=0.0, z=0.0)
Quaternion = message("geometry_msgs/Quaternion", x=0.0, y=0.0, z=0.0, w=0.0)
Pose = message("geometry_msgs/Pose", position=Point, orientation=Quaternion)
PoseStamped = message("geometry_msgs/PoseStamped", header=Header, pose=Pose)
Twist = message("geometry_msgs/Twist", linear=Vector3, angular=Vector3)
