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
from smdl.runtime.experiment import ExperimentServer, message_json, message_type
from smdl.runtime.keyed import KeyedView, declared_keys
from smdl.runtime.loading import Builder, StateFault, load_classes, run_context
from smdl.runtime.prepare import build_all, call_quietly, declared_problems, first_entry
from smdl.runtime.table import (
    ERROR,
    FAILED,
    FINISHED,
    PREEMPTED,
    Preemption,
    Result,
    Settings,
    Table,
    Userdata,
    ask_to_stop,
    check_success,
)
from smdl.runtime.text import describe, plain_outcome, safe_repr

# How one table's loop ended: (machine outcome or None, PREEMPTED / ERROR or None, message, last state)
Ending = tuple[str | None, str | None, str | None, str | None]


class Run:
    """What the states of one run share: the blackboard, the events, preemption, settings."""

    __slots__ = ("board", "control", "dropped", "emit", "seq", "settings", "trace")

    def __init__(
        self, board: Userdata, emit: OnEvent, control: Preemption, settings: Settings | None = None,
        trace: list[str] | None = None,
    ) -> None:
        self.board = board
        self.emit = emit
        self.control = control
        self.seq = itertools.count()
        self.settings = settings if settings is not None else Settings()
        self.trace = trace if trace is not None else []
        self.dropped: set[tuple[str, str]] = set()

    def view(self, name: str, state: Any) -> Any:
        """The blackboard as state ``name`` sees it: through its declared keys, if it declares any."""
        if self.settings.check_keys:
            keys = declared_keys(state)
            if keys is not None:
                return KeyedView(self.board, name, keys[0], keys[1], self.drop)
        return self.board

    def drop(self, state: str, key: str) -> None:
        """An undeclared write was dropped: say so once per state and key (a ``warning`` event)."""
        if (state, key) in self.dropped:
            return
        self.dropped.add((state, key))
        self.warn(state, f"state `{state}` wrote userdata key `{key}`, which it does not declare as an "
                         "output key; the value is dropped, as SMACH does")

    def warn(self, state: str | None, message: str) -> None:
        if self.emit is not None:
            self.emit({"event": "warning", "seq": next(self.seq), "stamp": time.time(), "state": state,
                       "message": message})

    def feedback(self, message: Any) -> None:
        """What a state sent with ``experiment_server.publish_feedback(msg)``: a ``feedback`` event."""
        if self.emit is not None:
            self.emit({
                "event": "feedback", "seq": next(self.seq), "stamp": time.time(),
                "state": self.trace[-1] if self.trace else None, "type": message_type(message),
                "feedback": message_json(message),
            })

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
    ready: dict[str, tuple[Any, Any]] = {}  # state name -> (its object, the userdata its execute() gets)
    control = run.control
    follow = run.settings.preempt == "follow"
    append = trace.append
    clock = time.time
    name = table.initial
    entered = clock()
    while True:
        append(name)
        try:
            state, board = ready[name]
        except KeyError:  # first entry: build it, check it, give it its view of the userdata
            try:
                state, board = ready[name] = first_entry(table, instances, build, run.view, name)
            except StateFault as fault:
                return run.fault(name, fault.message, fault.details)
        if control.requested:
            if not follow:
                return _preempted(run, instances, name, None, None)
            ask_to_stop(state)  # SMACH: the next state is preempted before it runs
        try:
            returned = state.execute(board)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 -- SystemExit and GeneratorExit from a state too
            return run.fault(name, f"state `{name}` raised {describe(exc)}", traceback.format_exc())
        if control.requested and not follow:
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
        if follow and control.requested and call_quietly(state, "preempt_requested") is False:
            control.requested = False  # the state serviced the request: the run goes on as usual (also
            # when its outcome ends this machine: the machine that contains it goes on as usual, as in SMACH)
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
    settings: Settings | None = None,
) -> Result:
    """Run ``table`` once from its initial state; never raises for a fault of a state.

    ``states`` maps state names to ready objects (neither imported nor constructed);
    ``settings`` says how existing classes are treated (run context, construction,
    preemption, userdata keys). A KeyboardInterrupt from a state ends the run as
    PREEMPTED: the final events are emitted, then it propagates.
    """
    board = userdata if isinstance(userdata, Userdata) else Userdata(userdata)
    successes = frozenset(check_success(table.success if success is None else success, table.outcomes))
    control = preemption if preemption is not None else Preemption()
    settings = settings if settings is not None else Settings()
    trace: list[str] = []
    run = Run(board, on_event, control, settings, trace)
    run_id = uuid.uuid4().hex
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
    server = ExperimentServer(lambda: control.requested, run.feedback)
    try:
        classes, problems = load_classes(
            table.plan, instances, run_context(table.sm_id, "", server, settings.context))
    except KeyboardInterrupt:
        end((None, PREEMPTED, "interrupted while importing the state classes", None))
        raise
    problems = problems or declared_problems(table, classes, instances)
    if problems:
        return end(run.fault(None, "; ".join(problems), None))
    for described in table.transitions:
        instances.setdefault(described, None)  # None until built on first entry
    build = Builder(table.plan, classes, table.sm_id, server, settings.context, settings.save_state)
    control.running = (trace, instances)
    try:
        fault = build_all(table, instances, build) if settings.construct == "eager" else None
        if fault is not None:
            ending = run.fault(None, fault.message, fault.details)
        else:
            ending = run_steps(table, run, instances, build, trace)
    except KeyboardInterrupt:
        last = trace[-1] if trace else None
        where = f"in state `{last}`" if last is not None else "while constructing the states"
        end((None, PREEMPTED, f"interrupted {where}", last))
        raise
    finally:
        control.running = None
        control.requested = False
    return end(ending)
