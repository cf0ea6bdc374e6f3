"""What a person at a terminal sees and does during a run: live progress and Ctrl-C.

Part of the command-line driver (the core never touches a terminal or a signal).
Standard library only: generated executors embed this module.
"""

import os
import signal
import threading
import time
from typing import Any

from smdl.runtime.events import Event
from smdl.runtime.table import Preemption

ELLIPSIS = "…"  # the progress line, cut to the terminal's width
SEPARATORS = "/{ "
MIN_ROOM = 8  # fewer columns than this for the states: the tail goes, then the line is cut
STOPPING = ("SIGINT", "SIGTERM", "SIGHUP")  # the signals that preempt a run (Ctrl-C, kill, the terminal closed)


class Progress:
    """Live progress on a terminal: current state, time in it, transitions so far.

    For a composed machine (a table with ``active_states``) the current state is every active
    path (:class:`~smdl.runtime.progress.ActiveStates`), the time is since that line last
    changed and the transitions are counted at every depth. The line never takes the
    terminal's last column (``width`` fixes the width, else it is asked at each draw).
    """

    def __init__(self, stream: Any, interval: float = 0.2, table: Any = None, width: int | None = None) -> None:
        self.stream = stream
        self.interval = interval
        self.width = width
        self.state: str | None = None
        self.since = time.monotonic()
        self.transitions = 0
        self.tree = table.active_states() if hasattr(table, "active_states") else None
        self.done = threading.Event()
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._tick, name="smdl-progress", daemon=True)

    def __call__(self, event: Event) -> None:
        kind = event["event"]
        with self.lock:
            if kind == "transition" and event["target"] is not None:
                self.transitions += 1
            if self.tree is not None:
                self.tree.update(event)
                shown = self.tree.text()
                if shown and shown != self.state:  # between a composite's end and its transition: unchanged
                    self._enter(shown)
            elif kind == "started":
                self._enter(event["initial"])
            elif kind == "transition" and event["target"] is not None:
                self._enter(event["target"])
            self._draw()

    def _enter(self, state: str) -> None:
        self.state = state
        self.since = time.monotonic()
        if not self.thread.is_alive():
            self.thread.start()

    def _tick(self) -> None:
        while not self.done.wait(self.interval):
            with self.lock:
                self._draw()

    def _draw(self) -> None:
        if self.state is None or self.done.is_set():
            return
        spent = time.monotonic() - self.since
        line = fit(self.state, f"  {spent:6.1f}s  {self.transitions} transition(s)", self._columns())
        self.stream.write(f"\r\x1b[K{line}")
        self.stream.flush()

    def _columns(self) -> int | None:
        if self.width is not None:
            return self.width
        try:
            return os.get_terminal_size(self.stream.fileno()).columns or None
        except (AttributeError, OSError, ValueError):
            return None

    def close(self) -> None:
        with self.lock:
            if self.done.is_set():
                return
            self.done.set()
            if self.state is not None:
                self.stream.write("\r\x1b[K")
                self.stream.flush()


class CtrlC:
    """Ctrl-C, SIGTERM and SIGHUP during a run: the first asks for preemption, a second one
    (of any of them) interrupts at once (KeyboardInterrupt).

    ``signum`` is the first signal received (None when none was): the exit code of a run it
    ended is ``128 + signum`` (130 Ctrl-C, 143 SIGTERM, 129 SIGHUP), as a shell reports a
    process killed by that signal. Handlers are installed in the main thread only, and the
    previous ones are put back when the run ends.
    """

    def __init__(self, preemption: Preemption, stream: Any) -> None:
        self.preemption = preemption
        self.stream = stream
        self.count = 0
        self.signum: int | None = None
        self.previous: dict[int, Any] = {}

    def __enter__(self) -> None:
        if threading.current_thread() is threading.main_thread():
            for name in STOPPING:
                number = getattr(signal, name, None)  # no SIGHUP on Windows
                if number is not None:
                    self.previous[number] = signal.signal(number, self._handle)

    def __exit__(self, *exc_info: object) -> None:
        for number, previous in self.previous.items():
            signal.signal(number, previous if previous is not None else signal.SIG_DFL)
        self.previous = {}

    def _handle(self, signum: int, frame: Any) -> None:
        self.count += 1
        if self.signum is None:
            self.signum = signum
        if self.count > 1:
            raise KeyboardInterrupt
        if signum == signal.SIGINT:
            self.stream.write("\nsmdl: preempting (Ctrl-C again to stop at once)\n")
        else:
            self.stream.write(f"\nsmdl: {signal.Signals(signum).name} received: preempting (a second signal or Ctrl-C stops at once)\n")
        self.stream.flush()
        self.preemption.request()


def is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty()) and os.environ.get("TERM") != "dumb"
    except (AttributeError, ValueError):
        return False



def fit(where: str, tail: str, width: int | None) -> str:
    """The progress line ``> WHERE`` + ``tail``, in fewer than ``width`` columns (the last one
    is left free, so the terminal never wraps). Too long, ``where`` keeps its end, where the
    running leaves are, cut at a path boundary; on a terminal too narrow for that the tail
    (time and count) goes first, and at the very last the line is cut."""
    line = f"> {where}{tail}"
    if width is None or len(line) < width:
        return line
    room = width - 1 - len("> ")
    if room - len(tail) >= MIN_ROOM:
        return f"> {shorten(where, room - len(tail))}{tail}"
    if room >= MIN_ROOM:
        return f"> {shorten(where, room)}"
    return line[: max(width - 1, 0)]


def shorten(where: str, room: int) -> str:
    """``where`` in at most ``room`` characters: ``…`` and its end, from a ``/``, ``{`` or space on."""
    if len(where) <= room:
        return where
    kept = where[len(where) - (room - len(ELLIPSIS)):]
    for index, char in enumerate(kept[: len(kept) // 2]):  # a boundary near the start: keep most of it
        if char in SEPARATORS:
            return ELLIPSIS + (kept[index:] if char == "{" else kept[index + 1:])
    return ELLIPSIS + kept
