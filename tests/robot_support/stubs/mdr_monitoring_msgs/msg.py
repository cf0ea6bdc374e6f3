"""mdr_monitoring_msgs: the execution state a scenario state may save."""

from fakemsg import Time, message

ExecutionState = message("mdr_monitoring_msgs/ExecutionState", stamp=Time, state_machine="", state="")
