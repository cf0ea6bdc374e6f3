"""std_msgs messages used by the real classes."""

from fakemsg import Time, message

Header = message("std_msgs/Header", seq=0, stamp=Time, frame_id="")
String = message("std_msgs/String", data="")
Bool = message("std_msgs/Bool", data=False)
Int32 = message("std_msgs/Int32", data=0)
Float64 = message("std_msgs/Float64", data=0.0)
Empty = message("std_msgs/Empty")
