"""Running a composed machine: nested machines as states of their parent's loop.

The flat loop (:func:`smdl.runtime.loop.run_steps`) is reused at every depth unchanged:
a ``machine`` state is an object whose ``execute`` runs the sub-machine's table with the
same loop, so flat specs keep their exact behaviour and events (and the generated
executors, which embed the flat loop, stay as they are). A sub-machine that ends in
ERROR or PREEMPTED raises :class:`Ended`; the parent's :class:`TreeRun` turns that back
into the same ending without a second ``error`` event. Not embedded in executors.
"""

import itertools
import sys
import threading
import time
from collections.abc import Mapping
from typing import Any

from smdl.runtime.events import OnEvent
from smdl.runtime.experiment import ExperimentServer
from smdl.runtime.loading import Builder
from smdl.runtime.loop import Ending, Run, run_steps
from smdl.runtime.prepare import build_all
from smdl.runtime.table import PREEMPTED, Preemption, Settings, Table, Userdata, ask_to_stop
from smdl.runtime.tree import CONCURRENCE, MACHINE, Node, Path, path_key

TAGGED = frozenset({"transition", "error", "warning", "feedback", "state_entered", "state_exited",
                    "concurrence_decided"})


class Ended(Exception):
    """A sub-machine ended in ERROR or PREEMPTED: its parent's loop ends the same way."""

    def __init__(self, ending: Ending) -> None:
        super().__init__(ending[2])
        self.ending = ending


class Shared:
    """What every machine of one composed run shares: the sink, the classes, the ready objects."""

    def __init__(self, emit: OnEvent, plan: Mapping[str, Any], ready: Mapping[str, Any],
                 paths: list[Path], control: Preemption, settings: Settings) -> None:
        self.lock = threading.RLock()  # events from concurrent branches are written one at a time
        self.numbers = itertools.count()
        self.sink = emit
        self.plan = plan
        self.classes: Mapping[str, Any] = {}
        self.ready = ready
        self.paths = paths
        self.control = control
        self.settings = settings
        # the class that runs a concurrence (smdl.runtime.concurrent, which imports this module),
        # given by run_tree: a plain attribute, so the executor that embeds both needs no import here
        self.concurrence: Any = None
        # a resumed run: the state each machine on the resumed path starts at (by the machine's path),
        # taken on that machine's first entry only
        self.start: dict[Path, str] = {}

    def emit(self, event: dict) -> None:
        """Write one event; ``seq`` is given here, under the lock, so it follows the written order."""
        with self.lock:
            event["seq"] = next(self.numbers)
            self.sink(event)  # type: ignore[misc]


class PathTrace(list):
    """A machine's trace of entered names that also records each entered state's path."""

    def __init__(self, paths: list[Path], prefix: Path) -> None:
        super().__init__()
        self.paths = paths
        self.prefix = prefix

    def append(self, name: str) -> None:  # type: ignore[override]
        super().append(name)
        self.paths.append((*self.prefix, name))


class TreeRun(Run):
    """The :class:`Run` of one machine of the tree (or of a concurrence's leaf branches): its
    events carry ``path`` (``prefix`` and the state's name) and ``machine`` (``sm_id``)."""

    def __init__(self, shared: Shared, prefix: Path, sm_id: str, board: Userdata, seq: Any, trace: list[str],
                 control: Any) -> None:
        super().__init__(board, self.tag if shared.sink is not None else None, control, shared.settings, trace)
        self.seq = seq
        self.shared = shared
        self.prefix = prefix
        self.sm_id = sm_id

    def tag(self, event: dict) -> None:
        if event.get("event") in TAGGED and event.get("state") is not None:
            event["path"] = [*self.prefix, event["state"]]
            event["machine"] = self.sm_id
        self.shared.emit(event)

    def fault(self, state: str | None, message: str, details: str | None) -> Ending:
        """A sub-machine's ending passes through as it is; anything else is reported here."""
        ended = sys.exc_info()[1]
        if isinstance(ended, Ended):
            _, failure, text, _ = ended.ending
            return None, failure, text, state
        return super().fault(state, self.by_path(state, message), details)

    def by_path(self, state: str | None, message: str) -> str:
        """``message`` about state ``state`` naming it by its path (``PICK/GRASP``, not ``GRASP``):
        the flat loop's messages start ``state `NAME```, and below the root a name alone is ambiguous."""
        said = f"state `{state}`"
        if state is None or not self.prefix or not message.startswith(said):
            return message
        return f"state `{path_key((*self.prefix, state))}`" + message[len(said):]

    def bracket(self, name: str, kind: str, outcome: str | None = None, result: str | None = None) -> None:
        """``state_entered`` (no outcome given) or ``state_exited`` of a composite state."""
        if self.emit is None:
            return
        event: dict[str, Any] = {"event": "state_exited" if outcome or result else "state_entered",
                                 "seq": next(self.seq), "stamp": time.time(), "state": name, "kind": kind}
        if outcome or result:
            event["outcome"] = outcome
            event["result"] = result
        self.emit(event)


class Level:
    """One machine of the tree at run time: its state objects (kept across re-entries) and loop."""

    def __init__(self, shared: Shared, node: Node, board: Userdata, seq: Any, control: Any = None) -> None:
        self.shared = shared
        self.node = node
        self.control = control if control is not None else shared.control
        self.trace = PathTrace(shared.paths, node.path)
        self.run = TreeRun(shared, node.path, node.sm_id, board, seq, self.trace, self.control)
        self.server = ExperimentServer(lambda: self.control.requested, self.run.feedback)
        table = node.table
        classes = {name: shared.classes[path_key((*node.path, name))] for name in table.plan
                   if path_key((*node.path, name)) in shared.classes}
        self.builder = Builder(table.plan, classes, node.sm_id, self.server, shared.settings.context,
                               shared.settings.save_state)
        self.instances: dict[str, Any] = {}
        for name in table.transitions:
            self.instances[name] = shared.ready.get(path_key((*node.path, name)))

    def build(self, name: str) -> Any:
        """The object of state ``name`` on its first entry: a user's class or a composite."""
        kind = self.node.kinds.get(name)
        if kind == MACHINE:
            return NestedMachine(self.below(self.node.machines[name]), name, self.run)
        if kind == CONCURRENCE:
            return self.shared.concurrence(self, name)
        return self.builder(name)

    def below(self, node: Node, control: Any = None) -> "Level":
        """The level of a machine nested in this one (its preemption ``control``: this level's)."""
        return Level(self.shared, node, self.run.board, self.run.seq, control if control is not None else self.control)

    def prepare(self) -> Any:
        """``construct = "eager"``: build every state of this machine, and below, now."""
        return build_all(self.node.table, self.instances, self.build)

    def steps(self) -> Ending:
        table = self.node.table
        if self.shared.start:
            start = self.shared.start.pop(self.node.path, None)
            if start is not None:  # a resumed run enters this machine at the state it stopped in, once
                table = Table(table.sm_id, start, table.outcomes, table.transitions, table.plan, table.success)
        return run_steps(table, self.run, self.instances, self.build, self.trace)

    def running(self) -> Any:
        """The object of the state running now (None between runs)."""
        return self.instances.get(self.trace[-1]) if self.trace else None

    def preempt(self) -> None:
        """Pass a preemption request to the state running now, at whatever depth."""
        ask_to_stop(self.running())


class NestedMachine:
    """A ``machine`` state: each entry runs its sub-machine from the initial state (R3)."""

    def __init__(self, level: Level, name: str, parent: TreeRun) -> None:
        self.level = level
        self.name = name
        self.parent = parent
        if parent.settings.construct == "eager":
            fault = level.prepare()
            if fault is not None:
                raise fault

    def get_registered_outcomes(self) -> list[str]:
        return list(self.level.node.table.outcomes)

    def execute(self, userdata: Any) -> str:
        self.parent.bracket(self.name, MACHINE)
        outcome, failure, message, state = self.level.steps()
        self.parent.bracket(self.name, MACHINE, outcome, failure)
        if failure is not None:
            if failure == PREEMPTED and state is not None:
                message = f"preempted in state `{path_key((*self.level.node.path, state))}`"
            raise Ended((None, failure, message, state))
        return outcome  # type: ignore[return-value]

    def request_preempt(self) -> None:
        self.level.preempt()

