"""One whole run of a composed machine (``started`` ... ``finished``), and results with paths.

Mirrors :func:`smdl.runtime.loop.run_machine` for a :class:`~smdl.runtime.tree.TreeTable`:
every class at every depth is imported and checked before the first state runs; then the
root machine's loop runs, nested machines inside it (:mod:`smdl.runtime.nested`). Not
embedded in generated executors.
"""

import itertools
import time
import uuid
from collections.abc import Iterable, Mapping
from typing import Any

from smdl.runtime.concurrent import ConcurrentState
from smdl.runtime.events import OnEvent
from smdl.runtime.loading import load_classes, run_context
from smdl.runtime.loop import Ending
from smdl.runtime.nested import Level, Shared
from smdl.runtime.prepare import declared_problems
from smdl.runtime.table import (
    FAILED,
    FINISHED,
    PREEMPTED,
    Preemption,
    Result,
    Settings,
    Userdata,
    check_success,
)
from smdl.runtime.tree import Path, TreeTable, path_keys


class PathResult(Result):
    """A :class:`Result` that also lists the path of every state entered, at every depth."""

    __slots__ = ("_paths",)

    def __init__(self, result: Result, path_trace: list[Path] | None) -> None:
        super().__init__(result.outcome, result.result, result.trace, result.duration_s, result.message,
                         result.userdata, result.run_id)
        self._paths = path_trace

    @property
    def path_trace(self) -> list[Path]:
        """Every state entered, as its path (a flat run's are its names, made when first asked)."""
        if self._paths is None:
            self._paths = [(name,) for name in self.trace]
        return self._paths


def flat_result(result: Result) -> PathResult:
    """A flat run's result: its paths are its names."""
    return PathResult(result, None)


def _ready(table: TreeTable, states: Mapping[Any, Any] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """Ready objects by path text, and the plan without the leaves they replace (also below a replaced
    composite)."""
    ready = path_keys(states)
    plan = {
        key: entry for key, entry in table.plan.items()
        if not any(key == name or key.startswith(name + "/") for name in ready)
    }
    return ready, plan


def _problems(table: TreeTable, classes: Mapping[str, Any], ready: Mapping[str, Any]) -> list[str]:
    problems: list[str] = []
    for node in table.root.walk():
        prefix = "/".join(node.path)
        def key(name: str, prefix: str = prefix) -> str:
            return f"{prefix}/{name}" if prefix else name
        local_classes = {name: classes[key(name)] for name in node.table.plan if key(name) in classes}
        local_ready = {name: ready[key(name)] for name in node.table.transitions if key(name) in ready}
        problems += declared_problems(node.table, local_classes, local_ready)
    return problems


def run_tree(
    table: TreeTable,
    userdata: Any = None,
    on_event: OnEvent = None,
    success: Iterable[str] | None = None,
    states: Mapping[Any, Any] | None = None,
    preemption: Preemption | None = None,
    settings: Settings | None = None,
) -> PathResult:
    """Run the composed machine once; like :func:`~smdl.runtime.loop.run_machine`, never raises for
    a fault of a state. ``states`` maps paths (``"PICK/GRASP"`` or tuples) to ready objects."""
    board = userdata if isinstance(userdata, Userdata) else Userdata(userdata)
    successes = frozenset(check_success(table.success if success is None else success, table.outcomes))
    control = preemption if preemption is not None else Preemption()
    settings = settings if settings is not None else Settings()
    seq = itertools.count()
    run_id = uuid.uuid4().hex
    paths: list[Path] = []
    ready, plan = _ready(table, states)
    started = time.perf_counter()

    shared = Shared(on_event, plan, ready, paths, control, settings)
    shared.concurrence = ConcurrentState
    shared.start = table.start_points()

    def end(ending: Ending, trace: list[str]) -> PathResult:
        outcome, failure, message, state = ending
        result = failure or (FINISHED if outcome in successes else FAILED)
        duration = time.perf_counter() - started
        if on_event is not None:
            shared.emit({
                "event": "finished", "seq": 0, "stamp": time.time(), "run_id": run_id,
                "sm_id": table.sm_id, "state": state, "outcome": outcome, "result": result,
                "duration_s": duration, "message": message, "userdata": board.as_dict(),
            })
        return PathResult(Result(outcome, result, trace, duration, message, board, run_id), paths)

    if on_event is not None:
        shared.emit({
            "event": "started", "seq": 0, "stamp": time.time(), "run_id": run_id,
            "sm_id": table.sm_id, "initial": table.start[0] if table.start else table.initial,
            "transitions": table.structure(), "machines": table.machines(),
        })
    try:
        classes, problems = load_classes(plan, {}, run_context(table.sm_id, "", None, settings.context))
    except KeyboardInterrupt:
        end((None, PREEMPTED, "interrupted while importing the state classes", None), [])
        raise
    shared.classes = classes
    root = Level(shared, table.root, board, seq)
    problems = problems or _problems(table, classes, ready)
    if problems:
        return end(root.run.fault(None, "; ".join(problems), None), root.trace)
    control.running = (root.trace, root.instances)
    try:
        fault = root.prepare() if settings.construct == "eager" else None
        if fault is not None:
            ending = root.run.fault(None, fault.message, fault.details)
        else:
            ending = root.steps()
    except KeyboardInterrupt:
        last = root.trace[-1] if root.trace else None
        where = f"in state `{last}`" if last is not None else "while constructing the states"
        end((None, PREEMPTED, f"interrupted {where}", last), root.trace)
        raise
    finally:
        control.running = None
        control.requested = False
    return end(ending, root.trace)


def check_tree(table: TreeTable, states: Mapping[Any, Any] | None, settings: Settings) -> list[str]:
    """:meth:`Machine.check` for a composed machine: imports, signatures, declared outcomes."""
    ready, plan = _ready(table, states)
    classes, problems = load_classes(plan, {}, run_context(table.sm_id, "", None, settings.context))
    return problems or _problems(table, classes, ready)
