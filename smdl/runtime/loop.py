"""The run loop: one implementation of the semantics, shared by ``smdl run``, the library
and every generated executor (which embeds this module).

:func:`run_machine` is one whole run (``started`` ... ``finished``); :func:`run_steps` is
the loop over the states of one table. The loop asks a ``build(name)`` callable for the
object of a state on its first entry and then only calls its ``execute(userdata)``, so
anything with that method can be a state, a nested machine included. :class:`Run` is
what every state of a run shares at any depth: blackboard, event sink and its sequence
numbers (one ``itertools.count``, safe to share between threads), and preemption.
"""

import itertools
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from smdl.runtime.events import OnEvent
from smdl.runtime.loading import Builder, StateFault, load_classes
from smdl.runtime.table import (
    ERROR,
    FAILED,
    FINISHED,
    PREEMPTED,
    Preemption,
    Result,
    Table,
    Userdata,
    check_success,
)
from smdl.runtime.text import describe, plain_outcome, safe_repr

# How one table's loop ended: (machine outcome or None, PREEMPTED / ERROR or None, message, last state)
Ending = tuple[str | None, str | None, str | None, str | None]


class Run:
    """What the states of one run share: the blackboard, the events and preemption."""

    __slots__ = ("board", "control", "emit", "seq")

    def __init__(self, board: Userdata, emit: OnEvent, control: Preemption) -> None:
        self.board = board
        self.emit = emit
        self.control = control
        self.seq = itertools.count()

    def fault(self, state: str | None, message: str, details: str | None) -> Ending:
        """Report an error (an ``error`` event) and end the loop with it."""
        if self.emit is not None:
            self.emit({
                "event": "error", "seq": next(self.seq), "stamp": time.time(),
                "state": state, "message": message, "traceback": details,
            })
        return None, ERROR, message, state

    def stopped(self, state: str, returned: Any, entered: float | None) -> None:
        """A ``transition`` event with no target: the state returned, but no transition is taken."""
        if self.emit is not None and entered is not None:
            left = time.time()
            self.emit({
                "event": "transition", "seq": next(self.seq), "stamp": left, "state": state,
                "outcome": plain_outcome(returned), "target": None, "duration_s": left - entered,
            })


def allowed_outcomes(row: Mapping[str, str]) -> str:
    return ", ".join(f"`{name}`" for name in row) or "nothing (it has no transitions)"


def bad_outcome_message(name: str, returned: Any, row: Mapping[str, str], why: BaseException) -> str:
    """Why ``returned`` picks no transition of state ``name``, and what it may return."""
    text = plain_outcome(returned)
    if text is None:
        what = f"returned {safe_repr(returned)} ({type(returned).__name__}) instead of an outcome name"
    elif isinstance(why, KeyError):
        what = f"returned `{text}`, which has no transition"
    else:  # a str subclass whose __hash__ or __eq__ raised
        what = f"returned `{text}` ({type(returned).__name__}), which cannot be looked up ({describe(why)})"
    return f"state `{name}` {what}; it may return {allowed_outcomes(row)}"


def _preempted(run: Run, instances: Mapping[str, Any], name: str, returned: Any, entered: float | None) -> Ending:
    run.stopped(name, returned, entered)
    try:
        stop = getattr(instances.get(name), "service_preempt", None)
        if callable(stop):
            stop()
    except Exception:  # noqa: BLE001, S110 -- the run ends PREEMPTED all the same
        pass
    return None, PREEMPTED, f"preempted in state `{name}`", name


def run_steps(table: Table, run: Run, instances: dict[str, Any], build: Callable[[str], Any],
              trace: list[str]) -> Ending:
    """Run ``table`` from its initial state until an outcome, a fault or preemption.

    ``instances`` holds the state objects by name (None: not built yet); entered names
    are appended to ``trace``. Emits one ``transition`` event per step (and ``error``);
    a KeyboardInterrupt propagates. Speed matters here: one step of a no-op state costs
    about as much as building one small dict, so the loop keeps to locals.
    """
    rows = table.transitions
    ends = frozenset(table.outcomes)
    emit = run.emit
    protos = table.transition_events() if emit is not None else {}
    seq = run.seq
    board = run.board
    control = run.control
    append = trace.append
    clock = time.time
    name = table.initial
    entered = clock()
    while True:
        append(name)
        state = instances[name]
        if state is None:  # first entry: build it
            try:
                state = instances[name] = build(name)
            except StateFault as fault:
                return run.fault(name, fault.message, fault.details)
        if control.requested:
            return _preempted(run, instances, name, None, None)
        try:
            returned = state.execute(board)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 -- SystemExit and GeneratorExit from a state too
            return run.fault(name, f"state `{name}` raised {describe(exc)}", traceback.format_exc())
        if control.requested:
            return _preempted(run, instances, name, returned, entered)
        try:
            if emit is None:
                target = rows[name][returned]
            else:  # the prepared event names the target: one lookup, not two
                event = protos[name][returned].copy()
                target = event["target"]
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 -- KeyError, TypeError, or a hostile __hash__
            run.stopped(name, returned, entered)
            return run.fault(name, bad_outcome_message(name, returned, rows[name], exc), None)
        if emit is not None:
            left = clock()
            event["seq"] = next(seq)
            event["stamp"] = left
            event["duration_s"] = left - entered
            emit(event)
            entered = left
        if target in ends:
            return target, None, None, name
        name = target


def run_machine(
    table: Table,
    userdata: Any = None,
    on_event: OnEvent = None,
    success: Iterable[str] | None = None,
    states: Mapping[str, Any] | None = None,
    preemption: Preemption | None = None,
) -> Result:
    """Run ``table`` once from its initial state; never raises for a fault of a state.

    ``states`` maps state names to ready objects (neither imported nor constructed).
    A KeyboardInterrupt from a state ends the run as PREEMPTED: the final events are
    emitted, then it propagates.
    """
    board = userdata if isinstance(userdata, Userdata) else Userdata(userdata)
    successes = frozenset(check_success(table.success if success is None else success, table.outcomes))
    control = preemption if preemption is not None else Preemption()
    run = Run(board, on_event, control)
    run_id = uuid.uuid4().hex
    trace: list[str] = []
    instances: dict[str, Any] = dict(states) if states else {}
    started = time.perf_counter()

    def end(ending: Ending) -> Result:
        outcome, failure, message, state = ending
        result = failure or (FINISHED if outcome in successes else FAILED)
        duration = time.perf_counter() - started
        if on_event is not None:
            on_event({
                "event": "finished", "seq": next(run.seq), "stamp": time.time(), "run_id": run_id,
                "sm_id": table.sm_id, "state": state, "outcome": outcome, "result": result,
                "duration_s": duration, "message": message, "userdata": board.as_dict(),
            })
        return Result(outcome, result, trace, duration, message, board, run_id)

    if on_event is not None:
        on_event({
            "event": "started", "seq": next(run.seq), "stamp": time.time(), "run_id": run_id,
            "sm_id": table.sm_id, "initial": table.initial, "transitions": table.structure(),
        })
    try:
        classes, problems = load_classes(table.plan, instances)
    except KeyboardInterrupt:
        end((None, PREEMPTED, "interrupted while importing the state classes", None))
        raise
    if problems:
        return end(run.fault(None, "; ".join(problems), None))
    for described in table.transitions:
        instances.setdefault(described, None)  # None until built on first entry
    control.running = (trace, instances)
    try:
        ending = run_steps(table, run, instances, Builder(table.plan, classes, {"sm_id": table.sm_id}), trace)
    except KeyboardInterrupt:
        last = trace[-1] if trace else None
        end((None, PREEMPTED, f"interrupted in state `{last}`", last))
        raise
    finally:
        control.running = None
        control.requested = False
    return end(ending)
