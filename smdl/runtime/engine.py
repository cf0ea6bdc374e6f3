"""The engine that runs a machine: one implementation of the semantics, standard library only.

``smdl generate executor`` copies the source of this module (everything below this
docstring) into every generated executor, so the runtime and the executors cannot drift
apart: they run the very same loop and emit the very same events. Keep it free of smdl
imports, of third-party imports and of ``from __future__`` imports.
"""

import argparse
import importlib
import inspect
import json
import os
import signal
import sys
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

FINISHED = "FINISHED"
FAILED = "FAILED"
PREEMPTED = "PREEMPTED"
ERROR = "ERROR"

EXIT_SUCCESS = 0
EXIT_OTHER_OUTCOME = 1
EXIT_USAGE = 2
EXIT_RUN_ERROR = 3
EXIT_INTERRUPTED = 130

Event = dict[str, Any]
OnEvent = Callable[[Event], Any] | None
# state name -> (module, class, constructor arguments)
Plan = Mapping[str, tuple[str, str, Mapping[str, Any]]]


class Userdata:
    """The blackboard the states of one run share: ``ud.key`` and ``ud["key"]`` are one entry."""

    def __init__(self, initial: Mapping[str, Any] | None = None, **entries: Any) -> None:
        if initial:
            self.__dict__.update(initial)
        self.__dict__.update(entries)

    def __getattr__(self, name: str) -> Any:
        # Only reached for a missing entry; declared so type checkers accept ``ud.anything``.
        raise AttributeError(f"userdata has no entry {name!r}")

    def __getitem__(self, key: str) -> Any:
        try:
            return self.__dict__[key]
        except KeyError:
            raise KeyError(key) from None

    def __setitem__(self, key: str, value: Any) -> None:
        self.__dict__[key] = value

    def __delitem__(self, key: str) -> None:
        del self.__dict__[key]

    def __contains__(self, key: object) -> bool:
        return key in self.__dict__

    def __iter__(self) -> Any:
        return iter(list(self.__dict__))

    def __len__(self) -> int:
        return len(self.__dict__)

    def get(self, key: str, default: Any = None) -> Any:
        return self.__dict__.get(key, default)

    def as_dict(self) -> dict[str, Any]:
        """A shallow copy of every entry (what the ``finished`` event reports)."""
        return dict(self.__dict__)

    def __repr__(self) -> str:
        return f"Userdata({self.__dict__!r})"


class Result:
    """How a run ended: ``result`` is FINISHED, FAILED, PREEMPTED or ERROR."""

    __slots__ = ("duration_s", "message", "outcome", "result", "run_id", "trace", "userdata")

    def __init__(
        self,
        outcome: str | None,
        result: str,
        trace: list[str],
        duration_s: float,
        message: str | None = None,
        userdata: Userdata | None = None,
        run_id: str = "",
    ) -> None:
        self.outcome = outcome
        self.result = result
        self.trace = trace
        self.duration_s = duration_s
        self.message = message
        self.userdata = userdata if userdata is not None else Userdata()
        self.run_id = run_id

    @property
    def success(self) -> bool:
        return self.result == FINISHED

    def __repr__(self) -> str:
        return (
            f"Result(outcome={self.outcome!r}, result={self.result!r}, "
            f"states={len(self.trace)}, duration_s={self.duration_s:.6f}, message={self.message!r})"
        )


class Table:
    """A machine as the engine sees it: names, transitions and how to build each state."""

    __slots__ = ("initial", "outcomes", "plan", "sm_id", "success", "transitions")

    def __init__(
        self,
        sm_id: str,
        initial: str,
        outcomes: Sequence[str],
        transitions: Mapping[str, Mapping[str, str]],
        plan: Plan,
        success: Sequence[str],
    ) -> None:
        self.sm_id = sm_id
        self.initial = initial
        self.outcomes = tuple(outcomes)
        self.transitions = transitions
        self.plan = plan
        self.success = tuple(success)

    def structure(self) -> list[dict[str, str]]:
        """Every transition as ``{source, target, name}``, in document order."""
        return [
            {"source": source, "target": target, "name": outcome}
            for source, row in self.transitions.items()
            for outcome, target in row.items()
        ]

    def with_arguments(self, overrides: Mapping[str, Mapping[str, Any]]) -> "Table":
        """A copy whose states get ``overrides[state]`` on top of their arguments."""
        plan = {}
        for name, (module, class_name, arguments) in self.plan.items():
            merged = dict(arguments)
            merged.update(overrides.get(name, {}))
            plan[name] = (module, class_name, merged)
        return Table(self.sm_id, self.initial, self.outcomes, self.transitions, plan, self.success)


class Preemption:
    """Thread-safe preemption requests for the runs of one machine.

    A request sets a flag the run loop reads between states and asks the running
    state to stop (its ``request_preempt()``). A request made while no run is going
    on applies to the next run. The flag is cleared when a run ends.
    """

    __slots__ = ("requested", "running")

    def __init__(self) -> None:
        self.requested = False
        self.running: tuple[list[str], dict[str, Any]] | None = None

    def request(self) -> None:
        self.requested = True
        running = self.running
        if running is None:
            return
        trace, instances = running
        if trace:
            ask = getattr(instances.get(trace[-1]), "request_preempt", None)
            if callable(ask):
                ask()


def check_success(success: Iterable[str], outcomes: Sequence[str]) -> tuple[str, ...]:
    """The success outcomes as a tuple; raises ValueError for one that is not declared."""
    chosen = tuple(success)
    unknown = [name for name in chosen if name not in outcomes]
    if unknown:
        declared = ", ".join(f"`{name}`" for name in outcomes) or "none"
        raise ValueError(f"success outcome `{unknown[0]}` is not declared (declared outcomes: {declared})")
    return chosen


def load_classes(plan: Plan, ready: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Import every state class before any state runs; all problems are reported at once."""
    modules: dict[str, Any] = {}
    classes: dict[str, Any] = {}
    problems: list[str] = []
    for name, (module_name, class_name, arguments) in plan.items():
        if name in ready:
            continue
        if module_name not in modules:
            try:
                modules[module_name] = importlib.import_module(module_name)
            except Exception as exc:  # noqa: BLE001 -- any import error is reported as data
                modules[module_name] = exc
        module = modules[module_name]
        if isinstance(module, BaseException):
            why = f"{type(module).__name__}: {module}"
            problems.append(f"state `{name}`: cannot import module `{module_name}` ({why})")
            continue
        cls = getattr(module, class_name, None)
        if cls is None or not callable(cls):
            problems.append(f"state `{name}`: module `{module_name}` has no class `{class_name}`")
            continue
        mismatch = _arguments_mismatch(cls, arguments)
        if mismatch:
            problems.append(f"state `{name}`: `{module_name}.{class_name}` {mismatch}")
            continue
        classes[name] = cls
    return classes, problems


def constructor_arguments(cls: Any, arguments: Mapping[str, Any], sm_id: str, state_name: str) -> dict[str, Any]:
    """The state's arguments plus ``sm_id`` and ``state_name`` where the constructor accepts them."""
    kwargs = dict(arguments)
    parameters = _parameters(cls)
    if parameters is None:
        return kwargs
    open_ended = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    for key, value in (("sm_id", sm_id), ("state_name", state_name)):
        named = key in parameters and parameters[key].kind in (
            inspect.Parameter.POSITIONAL_OR_KEYWORD,
            inspect.Parameter.KEYWORD_ONLY,
        )
        if key not in kwargs and (open_ended or named):
            kwargs[key] = value
    return kwargs


def _parameters(cls: Any) -> Mapping[str, inspect.Parameter] | None:
    try:
        return inspect.signature(cls).parameters
    except (TypeError, ValueError):  # builtins and C types may have no signature
        return None


def _arguments_mismatch(cls: Any, arguments: Mapping[str, Any]) -> str | None:
    try:
        signature = inspect.signature(cls)
    except (TypeError, ValueError):
        return None
    try:
        signature.bind(**constructor_arguments(cls, arguments, "", ""))
    except TypeError as exc:
        return f"cannot take the spec's arguments ({exc})"
    return None


def allowed_outcomes(row: Mapping[str, str]) -> str:
    return ", ".join(f"`{name}`" for name in row) or "nothing (it has no transitions)"


def _bad_outcome_message(name: str, returned: Any, row: Mapping[str, str]) -> str:
    if isinstance(returned, str):
        what = f"returned `{returned}`, which has no transition"
    else:
        what = f"returned {returned!r} ({type(returned).__name__}) instead of an outcome name"
    return f"state `{name}` {what}; it may return {allowed_outcomes(row)}"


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
    emit = on_event
    sm_id = table.sm_id
    run_id = uuid.uuid4().hex
    board = userdata if isinstance(userdata, Userdata) else Userdata(userdata)
    successes = frozenset(check_success(table.success if success is None else success, table.outcomes))
    control = preemption if preemption is not None else Preemption()
    trace: list[str] = []
    instances: dict[str, Any] = dict(states) if states else {}
    started = time.perf_counter()

    def end(outcome: str | None, result: str, message: str | None = None, state: str | None = None) -> Result:
        duration = time.perf_counter() - started
        if emit is not None:
            emit({
                "event": "finished", "run_id": run_id, "stamp": time.time(), "sm_id": sm_id,
                "state": state, "outcome": outcome, "result": result, "duration_s": duration,
                "message": message, "userdata": board.as_dict(),
            })
        return Result(outcome, result, trace, duration, message, board, run_id)

    def fail(state: str | None, message: str, details: str | None) -> Result:
        if emit is not None:
            emit({
                "event": "error", "run_id": run_id, "stamp": time.time(), "sm_id": sm_id,
                "state": state, "message": message, "traceback": details,
            })
        return end(None, ERROR, message, state)

    def exited(state: str, outcome: str | None, target: str | None, entered: float) -> None:
        if emit is not None:
            left = time.time()
            emit({
                "event": "state_exited", "run_id": run_id, "stamp": left, "sm_id": sm_id,
                "state": state, "outcome": outcome, "target": target, "duration_s": left - entered,
            })

    def preempted(state: str, returned: Any, entered: float, ran: bool) -> Result:
        if ran:
            exited(state, returned if isinstance(returned, str) else None, None, entered)
        stop = getattr(instances.get(state), "service_preempt", None)
        if callable(stop):
            stop()
        return end(None, PREEMPTED, f"preempted in state `{state}`", state)

    if emit is not None:
        emit({
            "event": "started", "run_id": run_id, "stamp": time.time(), "sm_id": sm_id,
            "initial": table.initial, "transitions": table.structure(),
        })
    try:
        classes, problems = load_classes(table.plan, instances)
    except KeyboardInterrupt:
        end(None, PREEMPTED, "interrupted while importing the state classes", None)
        raise
    if problems:
        return fail(None, "; ".join(problems), None)

    rows = table.transitions
    for described in rows:
        instances.setdefault(described, None)  # None until constructed on first entry
    ends = frozenset(table.outcomes)
    plan = table.plan
    append = trace.append
    clock = time.time
    name = table.initial
    entered = clock()
    control.running = (trace, instances)
    try:
        while True:
            append(name)
            if emit is not None:
                # One clock reading per transition: a state is entered when the previous one left.
                emit({"event": "state_entered", "run_id": run_id, "stamp": entered, "sm_id": sm_id, "state": name})
            state = instances[name]
            if state is None:  # first entry: construct it
                module_name, class_name, arguments = plan[name]
                cls = classes[name]
                try:
                    state = instances[name] = cls(**constructor_arguments(cls, arguments, sm_id, name))
                except Exception as exc:  # noqa: BLE001 -- a state's fault ends the run as data
                    why = f"{type(exc).__name__}: {exc}"
                    message = f"state `{name}`: constructing `{module_name}.{class_name}` raised {why}"
                    return fail(name, message, traceback.format_exc())
            if control.requested:
                return preempted(name, None, entered, False)
            try:
                returned = state.execute(board)
            except Exception as exc:  # noqa: BLE001 -- a state's fault ends the run as data
                message = f"state `{name}` raised {type(exc).__name__}: {exc}"
                return fail(name, message, traceback.format_exc())
            if control.requested:
                return preempted(name, returned, entered, True)
            try:
                target = rows[name][returned]
            except (KeyError, TypeError):
                exited(name, returned if isinstance(returned, str) else None, None, entered)
                return fail(name, _bad_outcome_message(name, returned, rows[name]), None)
            if emit is not None:
                left = clock()
                emit({
                    "event": "state_exited", "run_id": run_id, "stamp": left, "sm_id": sm_id,
                    "state": name, "outcome": returned, "target": target, "duration_s": left - entered,
                })
                entered = left
            if target in ends:
                return end(target, FINISHED if target in successes else FAILED, None, name)
            name = target
    except KeyboardInterrupt:
        end(None, PREEMPTED, f"interrupted in state `{name}`", name)
        raise
    finally:
        control.running = None
        control.requested = False


def _json_fallback(value: Any) -> Any:
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    return repr(value)


def event_json(event: Event) -> str:
    """One event as one line of JSON; values JSON cannot hold are written as their repr."""
    return json.dumps(event, default=_json_fallback, ensure_ascii=False)


class EventWriter:
    """Writes each event as one JSON line and flushes it, so a crash loses none."""

    def __init__(self, stream: Any) -> None:
        self.stream = stream

    def __call__(self, event: Event) -> None:
        self.stream.write(event_json(event) + "\n")
        self.stream.flush()


def fan_out(*callbacks: OnEvent) -> OnEvent:
    """One callback calling each given one in turn (None when there is none)."""
    chosen = [callback for callback in callbacks if callback is not None]
    if not chosen:
        return None
    if len(chosen) == 1:
        return chosen[0]

    def emit(event: Event) -> None:
        for callback in chosen:
            callback(event)

    return emit


def parse_userdata(text: str | None) -> dict[str, Any]:
    """``--userdata JSON``: a JSON object; raises ValueError with a readable message."""
    if text is None:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"--userdata is not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise TypeError("--userdata must be a JSON object, for example '{\"count\": 1}'")
    return value


def parse_assignments(items: Iterable[str], states: Iterable[str]) -> dict[str, dict[str, Any]]:
    """``--set STATE.ARGUMENT=VALUE`` options; VALUE is JSON when it parses, else a string."""
    known = list(states)
    overrides: dict[str, dict[str, Any]] = {}
    for item in items:
        key, equals, raw = item.partition("=")
        state, dot, argument = key.rpartition(".")
        if not equals or not dot or not state or not argument:
            raise ValueError(f"--set {item!r}: expected STATE.ARGUMENT=VALUE")
        if state not in known:
            raise ValueError(f"--set {item!r}: no state `{state}` (states: {', '.join(known)})")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        overrides.setdefault(state, {})[argument] = value
    return overrides


def exit_code(result: Result) -> int:
    """0 a success outcome, 1 another outcome, 3 an error, 130 preempted."""
    return {
        FINISHED: EXIT_SUCCESS,
        FAILED: EXIT_OTHER_OUTCOME,
        PREEMPTED: EXIT_INTERRUPTED,
    }.get(result.result, EXIT_RUN_ERROR)


def summary_line(table: Table, result: Result) -> str:
    transitions = max(len(result.trace) - 1, 0)
    head = f"{table.sm_id}: {result.result}"
    if result.outcome is not None:
        head += f" with outcome `{result.outcome}`"
    head += f" after {len(result.trace)} state(s), {transitions} transition(s), {result.duration_s:.3f}s"
    if result.message:
        head += f": {result.message}"
    return head


class Progress:
    """Live progress on a terminal: current state, time in it, transitions so far."""

    def __init__(self, stream: Any, interval: float = 0.2) -> None:
        self.stream = stream
        self.interval = interval
        self.state: str | None = None
        self.since = time.monotonic()
        self.transitions = 0
        self.done = threading.Event()
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._tick, name="smdl-progress", daemon=True)

    def __call__(self, event: Event) -> None:
        kind = event["event"]
        with self.lock:
            if kind == "state_entered":
                if self.state is not None:
                    self.transitions += 1
                self.state = event["state"]
                self.since = time.monotonic()
                if not self.thread.is_alive():
                    self.thread.start()
            self._draw()

    def _tick(self) -> None:
        while not self.done.wait(self.interval):
            with self.lock:
                self._draw()

    def _draw(self) -> None:
        if self.state is None or self.done.is_set():
            return
        spent = time.monotonic() - self.since
        self.stream.write(f"\r\x1b[K> {self.state}  {spent:6.1f}s  {self.transitions} transition(s)")
        self.stream.flush()

    def close(self) -> None:
        with self.lock:
            self.done.set()
            if self.state is not None:
                self.stream.write("\r\x1b[K")
                self.stream.flush()


class CtrlC:
    """First Ctrl-C asks for preemption; a second one interrupts at once (KeyboardInterrupt)."""

    def __init__(self, preemption: Preemption, stream: Any) -> None:
        self.preemption = preemption
        self.stream = stream
        self.count = 0
        self.previous: Any = None

    def __enter__(self) -> None:
        if threading.current_thread() is threading.main_thread():
            self.previous = signal.signal(signal.SIGINT, self._handle)

    def __exit__(self, *exc_info: object) -> None:
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)

    def _handle(self, signum: int, frame: Any) -> None:
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt
        self.stream.write("\nsmdl: preempting (Ctrl-C again to stop at once)\n")
        self.stream.flush()
        self.preemption.request()


def drive(
    table: Table,
    runner: Callable[..., Result],
    preemption: Preemption,
    userdata: str | None = None,
    assignments: Sequence[str] = (),
    events: str | None = None,
    success: Sequence[str] = (),
    quiet: bool = False,
    paths: Sequence[str] = (),
    stdout: Any = None,
    stderr: Any = None,
) -> int:
    """Run a machine from command line options; returns the exit code.

    ``runner(table, userdata, on_event, success)`` runs it. Shared by ``smdl run`` and
    the generated executors' ``main()`` so both behave the same.
    """
    out = stdout if stdout is not None else sys.stdout
    err = stderr if stderr is not None else sys.stderr
    try:
        board = parse_userdata(userdata)
        overrides = parse_assignments(assignments, table.plan)
        chosen = check_success(success, table.outcomes) if success else None
    except (ValueError, TypeError) as exc:
        err.write(f"smdl: {exc}\n")
        return EXIT_USAGE
    if overrides:
        table = table.with_arguments(overrides)
    for folder in reversed(list(paths)):
        if folder not in sys.path:
            sys.path.insert(0, folder)
    handle = None
    writer: OnEvent = None
    if events == "-":
        writer = EventWriter(out)
    elif events:
        try:
            handle = open(events, "w", encoding="utf-8")  # noqa: SIM115 -- closed below, after the run
        except OSError as exc:
            err.write(f"smdl: cannot write events to {events!r}: {exc.strerror or exc}\n")
            return EXIT_USAGE
        writer = EventWriter(handle)
    progress = Progress(err) if not quiet and _is_terminal(err) else None
    result: Result | None = None
    try:
        with CtrlC(preemption, err):
            result = runner(table, board, fan_out(writer, progress), chosen)
    except KeyboardInterrupt:
        result = None
    except OSError as exc:  # the events file became unwritable during the run
        if progress is not None:
            progress.close()
        err.write(f"smdl: run stopped: cannot write events ({exc.strerror or exc})\n")
        return EXIT_RUN_ERROR
    finally:
        if progress is not None:
            progress.close()
        if handle is not None:
            handle.close()
    if result is None:
        if not quiet:
            err.write(f"{table.sm_id}: PREEMPTED: interrupted\n")
        return EXIT_INTERRUPTED
    if not quiet:
        err.write(summary_line(table, result) + "\n")
    return exit_code(result)


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty()) and os.environ.get("TERM") != "dumb"
    except (AttributeError, ValueError):
        return False


def argument_parser(prog: str | None, description: str) -> argparse.ArgumentParser:
    """The options of ``smdl run`` that make sense without a spec (for the executors)."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--userdata", metavar="JSON", help="initial userdata, a JSON object")
    parser.add_argument(
        "--set", dest="assignments", metavar="STATE.ARGUMENT=VALUE", action="append", default=[],
        help="override a state's constructor argument (VALUE is JSON, else a string); repeatable",
    )
    parser.add_argument("--events", metavar="FILE", help="write monitoring events as JSON lines to FILE (- for stdout)")
    parser.add_argument(
        "--success", metavar="OUTCOME", action="append", default=[],
        help="an outcome that counts as success (repeatable)",
    )
    parser.add_argument("--path", dest="paths", metavar="DIR", action="append", default=[],
                        help="add DIR to the Python path to find state modules (repeatable)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress and no summary line")
    return parser
