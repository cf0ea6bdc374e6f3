"""Running machines: load a spec, import its state classes, run it, watch its events.

>>> import smdl
>>> machine = smdl.load("examples/demo/pick_and_place.toml")   # doctest: +SKIP
>>> machine.run().result                                          # doctest: +SKIP
'FINISHED'

See ``docs/runtime.md``.
"""

from smdl.runtime.errors import SpecError
from smdl.runtime.events import EventWriter, event_json
from smdl.runtime.experiment import ExperimentServer, message_json
from smdl.runtime.keyed import UndeclaredKeyError
from smdl.runtime.loading import constructor_arguments
from smdl.runtime.machine import Machine, load, loads, table_of
from smdl.runtime.state import State
from smdl.runtime.table import ERROR, FAILED, FINISHED, PREEMPTED, Result, Settings, Userdata

__all__ = [
    "ERROR",
    "FAILED",
    "FINISHED",
    "PREEMPTED",
    "EventWriter",
    "ExperimentServer",
    "Machine",
    "Result",
    "Settings",
    "SpecError",
    "State",
    "UndeclaredKeyError",
    "Userdata",
    "constructor_arguments",
    "event_json",
    "load",
    "loads",
    "message_json",
    "table_of",
]
