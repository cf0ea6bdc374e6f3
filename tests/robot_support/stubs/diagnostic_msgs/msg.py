"""diagnostic_msgs: the key-value pairs the mas behaviours put in their dispatch messages."""

from fakemsg import message

KeyValue = message("diagnostic_msgs/KeyValue", key="", value="")
