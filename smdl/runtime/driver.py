"""The command-line driver of a run: options, the events file, progress, Ctrl-C, exit codes.

Shared by ``smdl run`` (click parses its options) and every generated executor's
``main()`` (argparse, below), so both behave the same. The core (``loop``) knows nothing
of this module. Standard library only: generated executors embed it, and the exit codes
and ``same_file`` it imports from smdl are embedded with it.
"""

import argparse
import json
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any, NoReturn

from smdl.exit_codes import FINDINGS, INTERRUPTED, OK, RUN_ERROR, USAGE
from smdl.fileio import same_file
from smdl.runtime.events import EventWriter, OnEvent, fan_out
from smdl.runtime.send import MonitorProblem, MonitorSender, default_robot_name, monitor_token
from smdl.runtime.table import FAILED, FINISHED, PREEMPTED, Preemption, Result, Settings, Table, check_success
from smdl.runtime.terminal import CtrlC, Progress, is_terminal
from smdl.runtime.text import describe

Runner = Callable[[Table, Any, OnEvent, Sequence[str] | None, Settings], Result]
THREAD_WAIT_S = 5.0  # how long a process waits, after its run, for threads its states left running


class RunOptions:
    """The options of one command-line run, however they were parsed.

    ``protect`` names files the events must never overwrite (the spec, the executor).
    ``monitor`` is a ``smdl monitor`` URL to send the events to too, as ``robot``, with the
    token in ``token_file``.
    """

    __slots__ = ("assignments", "check_keys", "construct", "context", "events", "monitor", "paths", "preempt",
                 "protect", "quiet", "robot", "success", "token_file", "userdata")

    def __init__(
        self,
        userdata: str | None = None,
        assignments: Sequence[str] = (),
        events: str | None = None,
        success: Sequence[str] = (),
        quiet: bool = False,
        paths: Sequence[str] = (),
        protect: Sequence[str] = (),
        context: Sequence[str] = (),
        construct: str = "lazy",
        preempt: str = "end",
        check_keys: bool = True,
        monitor: str | None = None,
        robot: str | None = None,
        token_file: str | None = None,
    ) -> None:
        self.userdata = userdata
        self.assignments = tuple(assignments)
        self.events = events
        self.success = tuple(success)
        self.quiet = quiet
        self.paths = tuple(paths)
        self.protect = tuple(protect)
        self.context = tuple(context)
        self.construct = construct
        self.preempt = preempt
        self.check_keys = check_keys
        self.monitor = monitor
        self.robot = robot
        self.token_file = token_file


class UsageProblem(Exception):
    """A bad option value: reported as ``smdl: MESSAGE``, exit 2."""


def _json(text: str, option: str) -> Any:
    """``text`` parsed as JSON; UsageProblem for text nested deeper than the parser goes, or for
    an integer longer than Python converts (in smdl's words, not Python's advice)."""
    try:
        return json.loads(text)
    except RecursionError:
        raise UsageProblem(f"{option}: the JSON is nested too deeply") from None
    except json.JSONDecodeError:
        raise
    except ValueError:  # an integer of more digits than int() converts
        limit = getattr(sys, "get_int_max_str_digits", lambda: 4300)()
        raise UsageProblem(f"{option}: an integer of more than {limit} digits cannot be read; "
                           "to pass the digits as text, quote them as a JSON string") from None


def parse_userdata(text: str | None) -> dict[str, Any]:
    """``--userdata JSON``: a JSON object."""
    if text is None:
        return {}
    try:
        value = _json(text, "--userdata")
    except json.JSONDecodeError as exc:
        raise UsageProblem(f"--userdata is not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise UsageProblem("--userdata must be a JSON object, for example '{\"count\": 1}'")
    return value


def parse_assignments(items: Iterable[str], states: Iterable[str]) -> dict[str, dict[str, Any]]:
    """``--set STATE.ARGUMENT=VALUE`` options; VALUE is JSON when it parses, else a string."""
    known = list(states)
    overrides: dict[str, dict[str, Any]] = {}
    for item in items:
        key, equals, raw = item.partition("=")
        state, dot, argument = key.rpartition(".")
        if not equals or not dot or not state or not argument:
            raise UsageProblem(f"--set {item!r}: expected STATE.ARGUMENT=VALUE")
        if state not in known:
            raise UsageProblem(f"--set {item!r}: no state `{state}` (states: {', '.join(known)})")
        try:
            value = _json(raw, f"--set {key}")
        except json.JSONDecodeError:
            value = raw
        overrides.setdefault(state, {})[argument] = value
    return overrides


def parse_context(items: Iterable[str]) -> dict[str, Any]:
    """``--context NAME=VALUE`` options; VALUE is JSON when it parses, else a string."""
    context: dict[str, Any] = {}
    for item in items:
        name, equals, raw = item.partition("=")
        if not equals or not name.isidentifier():
            raise UsageProblem(f"--context {item!r}: expected NAME=VALUE, NAME a Python identifier")
        try:
            context[name] = _json(raw, f"--context {name}")
        except json.JSONDecodeError:
            context[name] = raw
    return context


def exit_code(result: Result) -> int:
    """0 a success outcome, 1 another outcome, 3 an error, 130 preempted."""
    return {FINISHED: OK, FAILED: FINDINGS, PREEMPTED: INTERRUPTED}.get(result.result, RUN_ERROR)


def summary_line(table: Table, result: Result) -> str:
    transitions = max(len(result.trace) - 1, 0)
    head = f"{table.sm_id}: {result.result}"
    if result.outcome is not None:
        head += f" with outcome `{result.outcome}`"
    head += f" after {len(result.trace)} state(s), {transitions} transition(s), {result.duration_s:.3f}s"
    if result.message:
        head += f": {result.message}"
    return head


def _prepare(table: Table, options: RunOptions) -> tuple[Table, dict[str, Any], tuple[str, ...] | None, Settings]:
    board = parse_userdata(options.userdata)
    overrides = parse_assignments(options.assignments, table.plan)
    context = parse_context(options.context)
    try:
        chosen = check_success(options.success, table.outcomes) if options.success else None
        settings = Settings(context, options.construct, options.preempt, options.check_keys)
    except ValueError as exc:
        raise UsageProblem(str(exc)) from None
    return (table.with_arguments(overrides) if overrides else table), board, chosen, settings


def _open_events(target: str | None, protect: Sequence[str], stdout: Any) -> tuple[Any, OnEvent]:
    """The events file (or None) and its writer; UsageProblem when it cannot or must not be written."""
    if target is None:
        return None, None
    if not target:
        raise UsageProblem("--events needs a file name (or - for standard output), not an empty one")
    if target == "-":
        return None, EventWriter(stdout)
    overwritten = same_file(target, protect)
    if overwritten is not None:
        raise UsageProblem(f"--events {target!r} would overwrite `{overwritten}`, the file being run: refusing")
    try:
        handle = open(target, "wb", buffering=0)  # noqa: SIM115 -- closed by the caller, after the run
    except OSError as exc:
        raise UsageProblem(f"cannot write events to {target!r}: {exc.strerror or exc}") from None
    return handle, EventWriter(handle)


def _open_monitor(options: RunOptions) -> MonitorSender | None:
    """The sender of ``--monitor`` (or None); UsageProblem for a URL or token file it cannot use."""
    if options.monitor is None or options.monitor == "":
        return None
    try:
        token = monitor_token(options.token_file or None)
        return MonitorSender(options.monitor, options.robot or default_robot_name(), token, options.events)
    except MonitorProblem as exc:
        raise UsageProblem(str(exc)) from None


def _close_monitor(sender: MonitorSender, err: Any) -> None:
    """Let the sender finish (within its bound) and say once what did not reach the monitor."""
    try:
        warning = sender.close()
        if warning is not None:
            err.write(warning + "\n")
    except (OSError, ValueError):  # a closed or broken stderr: the monitor never changes how a run ends
        pass


def _close(handle: Any, target: str | None) -> str | None:
    """Close the events file; the problem as text when its last write fails (a full disk)."""
    if handle is None:
        return None
    try:
        handle.close()
    except OSError as exc:
        return f"cannot write events to {target!r}: {exc.strerror or exc}"
    return None


def drive(
    table: Table,
    runner: Runner,
    preemption: Preemption,
    options: RunOptions,
    stdout: Any = None,
    stderr: Any = None,
) -> int:
    """Run a machine from command line options; returns the exit code.

    ``runner(table, userdata, on_event, success)`` runs it. Every way a run can end gives
    a message on stderr (unless ``quiet``) and an exit code from ``smdl.exit_codes``.
    """
    out = stdout if stdout is not None else sys.stdout
    err = stderr if stderr is not None else sys.stderr
    try:
        table, board, chosen, settings = _prepare(table, options)
        handle, writer = _open_events(options.events, options.protect, out)
        try:
            sender = _open_monitor(options)
        except UsageProblem:
            _close(handle, options.events)
            raise
        if sender is not None and isinstance(writer, EventWriter):
            writer.tap = sender.offer  # the line the file got, not encoded twice
    except UsageProblem as exc:
        err.write(f"smdl: {exc}\n")
        return USAGE
    except KeyboardInterrupt:
        err.write("\nsmdl: interrupted before the run started\n")
        return INTERRUPTED
    for folder in reversed(options.paths):
        if folder not in sys.path:
            sys.path.insert(0, folder)
    progress = Progress(err, table=table) if not options.quiet and is_terminal(err) else None
    result: Result | None = None
    problem: str | None = None
    signals = CtrlC(preemption, err)
    try:
        with signals:
            result = runner(table, board, fan_out(writer, sender if writer is None else None, progress), chosen,
                            settings)
    except KeyboardInterrupt:
        result = None
    except OSError as exc:  # the events file (or the terminal) became unwritable during the run
        problem = f"run stopped: cannot write events ({exc.strerror or exc})"
    except Exception as exc:  # noqa: BLE001 -- never a traceback: say what broke
        problem = f"run stopped: internal error ({describe(exc)})"
    finally:
        if progress is not None:
            progress.close()
        closing = _close(handle, options.events)
        if sender is not None:
            _close_monitor(sender, err)
    if isinstance(writer, EventWriter) and writer.rewritten and not options.quiet:
        err.write(f"smdl: {writer.rewritten} event(s) held values that JSON cannot represent (NaN, a value "
                  "containing itself, an object whose repr fails, ...); they were written as text\n")
    return _report(table, result, problem or closing, options.quiet, err, signals.signum)


def _report(table: Table, result: Result | None, problem: str | None, quiet: bool, err: Any,
            signum: int | None = None) -> int:
    """Say how the run ended; the exit code. A run a signal preempted or stopped exits 128 + its number."""
    if problem is not None:
        err.write(f"smdl: {problem}\n")
        return RUN_ERROR
    stopped = INTERRUPTED if signum is None else 128 + signum
    if result is None:
        if not quiet:
            err.write(f"{table.sm_id}: PREEMPTED: interrupted\n")
        return stopped
    if not quiet:
        err.write(summary_line(table, result) + "\n")
    code = exit_code(result)
    return stopped if code == INTERRUPTED else code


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
    parser.add_argument("--context", metavar="NAME=VALUE", action="append", default=[],
                        help="a run-context entry: constructor parameters NAME get VALUE (JSON, else a string); "
                             "repeatable")
    parser.add_argument("--construct", choices=Settings.CONSTRUCT, default="lazy",
                        help="build each state on its first entry (lazy) or all before the first runs (eager)")
    parser.add_argument("--preempt", choices=Settings.PREEMPT, default="end",
                        help="on preemption end the run (end) or follow the state's outcome (follow, as SMACH)")
    parser.add_argument("--ignore-userdata-keys", action="store_true",
                        help="give every state the whole userdata, even those that declare their keys")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress and no summary line")
    parser.add_argument("--monitor", metavar="URL", default=os.environ.get("SMDL_MONITOR") or None,
                        help="also send the events to a smdl monitor at URL (default: $SMDL_MONITOR)")
    parser.add_argument("--robot", metavar="NAME", help="the robot the monitor shows the run under (default: the "
                                                        "host name)")
    parser.add_argument("--token-file", metavar="FILE", default=os.environ.get("SMDL_TOKEN_FILE") or None,
                        help="the monitor's token, in FILE (default: $SMDL_TOKEN_FILE)")
    return parser


def run_options(namespace: argparse.Namespace, protect: Sequence[str] = ()) -> RunOptions:
    """The parsed ``argument_parser()`` options as :class:`RunOptions`."""
    return RunOptions(
        userdata=namespace.userdata, assignments=namespace.assignments, events=namespace.events,
        success=namespace.success, quiet=namespace.quiet, paths=namespace.paths, protect=protect,
        context=namespace.context, construct=namespace.construct, preempt=namespace.preempt,
        check_keys=not namespace.ignore_userdata_keys, monitor=getattr(namespace, "monitor", None),
        robot=getattr(namespace, "robot", None), token_file=getattr(namespace, "token_file", None),
    )


def running_threads() -> frozenset[threading.Thread]:
    """Every thread running now (taken before a run, so that :func:`exit_process` knows the run's own)."""
    return frozenset(threading.enumerate())


def leftover_threads(before: frozenset[threading.Thread] = frozenset()) -> list[threading.Thread]:
    """The threads started since ``before`` that would keep the process alive at exit: running,
    not daemons, not this one."""
    here = threading.current_thread()
    return [thread for thread in threading.enumerate()
            if thread.is_alive() and not thread.daemon and thread is not here and thread not in before]


def exit_process(code: int, before: frozenset[threading.Thread] = frozenset(), stderr: Any = None,
                 wait_s: float = THREAD_WAIT_S) -> NoReturn:
    """End the process of a command-line run with ``code``, even when a state left a thread running.

    Python waits at exit for every thread that is not a daemon, so a state that started one and
    left it running would keep the process alive after its run ended. Such threads (started
    since ``before``, :func:`running_threads` taken before the run) get ``wait_s`` seconds to
    end; those still running then are named on stderr and the process exits without them
    (``os._exit``, after flushing the standard streams), with the run's code.
    """
    threads = leftover_threads(before)
    deadline = time.monotonic() + wait_s
    for thread in threads:
        thread.join(max(deadline - time.monotonic(), 0.0))
    running = [thread for thread in threads if thread.is_alive()]
    if not running:
        sys.exit(code)
    err = stderr if stderr is not None else sys.stderr
    names = ", ".join(f"`{thread.name}`" for thread in running)
    try:
        err.write(f"smdl: the run has ended but {len(running)} thread(s) a state started still run ({names}); "
                  f"waited {wait_s:g} s for them, exiting without them\n")
        for stream in (sys.stdout, err):
            stream.flush()
    except (OSError, ValueError):  # a closed or broken stream: exit all the same
        pass
    os._exit(code)
