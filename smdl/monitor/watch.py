"""``smdl monitor --watch PATH``: tail events files as runs write them (standard library only).

A path is a file, or a folder whose ``*.jsonl`` files are watched (new ones included, not its
sub-folders). Every ``interval_s`` each file is read on from where it was left; only complete
lines are ingested (a line being written waits for its newline). A file that shrinks or is
replaced (``smdl run --events`` truncates it for the next run) is read again from its start:
``(run_id, seq)`` makes that, and a run that also POSTs its events, store each event once.

A watched run is stored under the robot the store already has for it (its POSTs came first),
else under ``robot`` (``--watch-robot``, default the monitor's host name). Nothing in a line is
ever taken as a path: only the watched paths are read.
"""

from __future__ import annotations

import json
import os
import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any

MAX_LINE = 8 * 1024 * 1024  # a line longer than this is skipped (as a POST body over the cap would be)
READ = 4 * 1024 * 1024  # bytes read from one file per turn
MAX_SAID = 20  # rejected lines reported on stderr per file


class Tail:
    """Where a watched file was left: its identity, the offset read, the part line after it,
    the run its last ``started`` line named, the lines read."""

    __slots__ = ("identity", "lines", "offset", "partial", "run_id", "said", "skipping")

    def __init__(self, identity: tuple[int, int]) -> None:
        self.identity = identity
        self.offset = 0
        self.partial = b""
        self.run_id: str | None = None
        self.lines = 0
        self.said = 0
        self.skipping = False


def watched_files(paths: Iterable[str]) -> list[str]:
    """The files the watched paths name now: files as given, folders' ``*.jsonl`` files."""
    found: list[str] = []
    for path in paths:
        if os.path.isdir(path):
            try:
                names = sorted(os.listdir(path))
            except OSError:
                continue
            found.extend(os.path.join(path, name) for name in names
                         if name.endswith(".jsonl") and os.path.isfile(os.path.join(path, name)))
        elif os.path.isfile(path):
            found.append(path)
    return found


def started_run(raw: bytes) -> str | None:
    """The run id of a ``started`` line (None for any other line)."""
    if b'"started"' not in raw:
        return None
    try:
        event = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    if isinstance(event, dict) and event.get("event") == "started" and isinstance(event.get("run_id"), str):
        return str(event["run_id"])
    return None


class Watcher:
    """A thread that tails the watched paths into ``store`` and tells ``tell`` what it stored."""

    def __init__(self, store: Any, paths: Sequence[str], robot: str,
                 tell: Callable[[dict[str, list[int]]], None] | None = None, interval_s: float = 0.5,
                 err: Any = None) -> None:
        self.store = store
        self.paths = tuple(paths)
        self.robot = robot
        self.tell = tell
        self.interval_s = interval_s
        self.err = err
        self.tails: dict[str, Tail] = {}
        self.stopping = threading.Event()
        self.thread: threading.Thread | None = None
        self.stored = 0

    def start(self) -> None:
        self.thread = threading.Thread(target=self._loop, name="smdl-monitor-watch", daemon=True)
        self.thread.start()

    def stop(self) -> None:
        self.stopping.set()
        if self.thread is not None:
            self.thread.join(10)

    def _loop(self) -> None:
        while not self.stopping.is_set():
            try:
                self.poll()
            except Exception as exc:  # noqa: BLE001 -- the watcher never dies: say it and go on
                self._say(f"watching stopped a turn: {exc}")
            self.stopping.wait(self.interval_s)

    def poll(self) -> int:
        """One turn over every watched file; the number of events newly stored."""
        before = self.stored
        present = watched_files(self.paths)
        for path in present:
            while self._read(path):  # a file with more than one read's worth: read it all now
                if self.stopping.is_set():
                    break
        for gone in set(self.tails) - set(present):
            del self.tails[gone]
        return self.stored - before

    def _read(self, path: str) -> bool:
        """Ingest the complete lines added to ``path``; True when more is left to read."""
        try:
            status = os.stat(path)
        except OSError:
            return False
        identity = (status.st_dev, status.st_ino)
        tail = self.tails.get(path)
        if tail is None or tail.identity != identity or status.st_size < tail.offset:
            tail = self.tails[path] = Tail(identity)
        if status.st_size == tail.offset:
            return False
        try:
            with open(path, "rb") as handle:
                handle.seek(tail.offset)
                data = handle.read(READ)
        except OSError as exc:
            self._say(f"{path}: cannot read it ({exc.strerror or exc})")
            return False
        tail.offset += len(data)
        skipped = tail.skipping  # the start of this data ends a line that was too long
        whole, newline, rest = (tail.partial + data).rpartition(b"\n")
        if not newline:
            whole, rest = b"", tail.partial + data
        lines = whole.split(b"\n") if newline else []
        if skipped:
            if newline:
                lines, tail.skipping = lines[1:], False
                tail.lines += 1
            else:
                rest = b""
        if lines:
            self._ingest(path, tail, lines)
        if len(rest) > MAX_LINE:
            self._say(f"{path}:{tail.lines + 1}: a line longer than {MAX_LINE} bytes is skipped", tail)
            rest, tail.skipping = b"", True
        tail.partial = rest
        return tail.offset < status.st_size

    def _ingest(self, path: str, tail: Tail, lines: list[bytes]) -> None:
        from smdl.monitor.access import keys

        segments: list[tuple[str | None, int, list[bytes]]] = []  # (run before it, first line number, lines)
        current = tail.run_id
        start = tail.lines
        segment: list[bytes] = []
        for number, raw in enumerate(lines, tail.lines + 1):
            run_id = started_run(raw)
            if run_id is not None and segment:
                segments.append((current, start, segment))
                segment, start = [], number - 1
            if run_id is not None:
                current = run_id
            segment.append(raw)
        if segment:
            segments.append((current, start, segment))
        tail.lines += len(lines)
        tail.run_id = current
        for run_id, first, part in segments:
            owner = started_run(part[0]) or run_id
            robot = self.robot
            if owner is not None:
                row = self.store.run(owner)
                if row is not None:
                    robot = row.robot
            report = self.store.ingest(part, robot, run_id=run_id)
            self.stored += report.stored
            for number, reason in report.rejected:
                self._say(f"{path}:{first + number}: {reason}", tail)
            if report.stored and self.tell is not None:
                self.tell(report.keys or keys(part, (number for number, _ in report.rejected), run_id))

    def _say(self, message: str, tail: Tail | None = None) -> None:
        if self.err is None:
            return
        if tail is not None:
            tail.said += 1
            if tail.said > MAX_SAID:
                return
        try:
            self.err.write(f"smdl monitor: --watch {message}\n")
            self.err.flush()
        except (OSError, ValueError):
            pass
