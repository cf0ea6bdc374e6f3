"""``--monitor URL``: send a run's events to ``smdl monitor``, never at the run's expense.

The run's thread only appends each event's JSON line to a bounded queue (the line the events
file wrote, else encoded as the events file would: the sending thread, which shares the
interpreter with the run, has only lines to join). A daemon thread
POSTs what is queued to ``URL/api/events`` in batches (JSON lines, ``X-Smdl-Robot``,
``X-Smdl-Run``, ``Authorization: Bearer`` with a token) over one kept-alive connection.

- A monitor that is down or answers 5xx: the batch is kept and sent again after a backoff
  (0.1 s doubling to 5 s); the queue goes on filling to :data:`SEND_QUEUE` events, beyond
  which new events are dropped (counted).
- A monitor that refuses the token (401, 403) or the request (another 4xx but 413): nothing
  more is sent. A batch over the body cap (413) is halved; one event alone over it is dropped.
- At the end of the run, what is queued gets a tenth of the run's time (at least 0.5 s, at
  most :data:`SEND_CLOSE_S`); a monitor that is failing then gets none.

What could not be sent is said once on stderr at the end, with how to upload it later
(``smdl runs import`` of the ``--events`` file, which is always whole). The exit code is
never changed. Standard library only (``http.client``, as ``urllib`` uses it, imported only
when a run sends): generated executors embed this module.
"""

import json
import os
import socket
import threading
import time
from collections import deque
from typing import Any

from smdl.runtime.events import event_json

SEND_QUEUE = 200_000  # events waiting to be sent; beyond: dropped (the events file keeps them)
SEND_BATCH = 20_000  # events per POST at most
SEND_BATCH_BYTES = 4 * 1024 * 1024  # bytes per POST at most (the monitor takes 8 MiB by default)
SEND_WAIT_S = 0.1  # how often an idle sender looks for new events
SEND_PAUSE_S = 0.2  # the pause after each batch sent, while the run goes on (a batch fills meanwhile):
# a robot that keeps up sends at most about 4 POSTs a second and leaves the run the interpreter; a backlog of
# a whole batch or more is sent without it
SEND_TIMEOUT_S = 5.0  # one POST's timeout
SEND_CLOSE_S = 5.0  # at the end of a run, how long what is queued may take to go at most ...
SEND_CLOSE_SHARE = 0.1  # ... and at most this share of the run's time (a run never waits long for its watchers)
SEND_CLOSE_MIN_S = 0.5  # ... but at least this long
SEND_BACKOFF_S = (0.1, 5.0)  # first and longest wait before a failed batch is sent again


class MonitorProblem(ValueError):
    """A ``--monitor`` URL or ``--token-file`` that cannot be used (a usage error)."""


def monitor_target(url: str) -> tuple[str, str, int, str]:
    """``(scheme, host, port, path of /api/events)`` of a monitor URL; MonitorProblem when it is not one."""
    # here, not at the top: `smdl run` without --monitor never loads it
    from urllib.parse import urlsplit

    parts = urlsplit(url.strip())
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise MonitorProblem(f"--monitor {url!r}: expected the monitor's address, as http://HOST:8765")
    try:
        port = parts.port or (443 if parts.scheme == "https" else 80)
    except ValueError:
        raise MonitorProblem(f"--monitor {url!r}: the port is not a number from 0 to 65535") from None
    if parts.query or parts.fragment or parts.username or parts.password:
        raise MonitorProblem(f"--monitor {url!r}: give the monitor's address only (a token goes in --token-file)")
    return parts.scheme, parts.hostname, port, parts.path.rstrip("/") + "/api/events"


def monitor_token(path: str | None) -> str | None:
    """The token in ``--token-file`` (its first line), None without one; MonitorProblem when unreadable."""
    if path is None:
        return None
    try:
        with open(path, "rb") as handle:
            data = handle.read(64 * 1024)
    except OSError as exc:
        raise MonitorProblem(f"--token-file {path!r}: cannot read it ({exc.strerror or exc})") from None
    lines = data.decode("utf-8", "replace").splitlines()
    token = lines[0].strip() if lines else ""
    if not token:
        raise MonitorProblem(f"--token-file {path!r} is empty")
    return token


class MonitorSender:
    """The event sink of ``--monitor``: never raises into the run, never waits for the monitor."""

    def __init__(self, url: str, robot: str, token: str | None = None, events_file: str | None = None,
                 queue_max: int = SEND_QUEUE) -> None:
        self.url = url
        self.scheme, self.host, self.port, self.path = monitor_target(url)
        self.robot = robot
        self.token = token
        self.events_file = events_file
        self.queue_max = queue_max
        self.queue: deque = deque()
        self.run_id: str | None = None
        self.offered = 0  # events given to the sender
        self.sent = 0  # events the monitor answered for (stored, duplicates or rejected)
        self.dropped = 0  # events left out: the queue was full, or one was too large
        self.refused = 0  # lines the monitor rejected
        self.problem: str | None = None  # the last reason a batch did not go
        self.given_up: str | None = None  # why nothing more is sent
        self.failing = False
        self.done = threading.Event()
        self.more = threading.Event()
        self.connection: Any = None  # an http.client connection, kept alive between batches
        self.began = time.monotonic()
        self.close_s = SEND_CLOSE_S
        self.thread = threading.Thread(target=self._loop, name="smdl-monitor-sender", daemon=True)
        self.thread.start()

    # -- the run's thread ---------------------------------------------------------------------

    def __call__(self, event: dict[str, Any]) -> None:
        self.offer(event, None)

    def offer(self, event: dict[str, Any], line: str | None) -> None:
        """Queue one event (with its JSON line when it is written already)."""
        self.offered += 1
        if self.run_id is None and event.get("event") == "started":
            self.run_id = event.get("run_id")
        if self.given_up is not None or len(self.queue) >= self.queue_max:
            self.dropped += 1
            return
        # encoded here, as the events file would: the sending thread takes no turn of the run to do it
        self.queue.append(line if line is not None else event_json(event))
        if len(self.queue) >= SEND_BATCH and not self.more.is_set():  # wake the sender once, not per event
            self.more.set()

    def close(self) -> str | None:
        """Send what is queued (within SEND_CLOSE_S), stop, and return the one warning to print, if any."""
        self.close_s = min(SEND_CLOSE_S, max(SEND_CLOSE_MIN_S, SEND_CLOSE_SHARE * (time.monotonic() - self.began)))
        self.done.set()
        self.more.set()
        self.thread.join(self.close_s)  # a POST still on its way then is not waited for (a daemon thread)
        unsent = self.offered - self.sent
        if self.connection is not None and not self.thread.is_alive():
            self.connection.close()
        if unsent <= 0 and not self.refused:
            return None
        parts = []
        if unsent > 0:
            why = self.given_up or self.problem or "it fell behind"
            parts.append(f"{unsent} of {self.offered} event(s) could not be sent to the monitor at {self.url} ({why})")
        if self.refused:
            parts.append(f"the monitor refused {self.refused} event(s)")
        upload = (f"`smdl runs import {self.events_file}` uploads the run later (the events file is whole)"
                  if self.events_file and self.events_file != "-"
                  else "run with --events FILE to keep every event for `smdl runs import`")
        return f"smdl: warning: {'; '.join(parts)}; {upload}"

    # -- the sending thread ---------------------------------------------------------------------

    def _loop(self) -> None:
        backoff = SEND_BACKOFF_S[0]
        batch: list[str] = []
        deadline: float | None = None
        while True:
            if self.done.is_set() and deadline is None:
                deadline = time.monotonic() + self.close_s
                if self.failing:
                    return
            if not batch:
                if not self.queue:
                    if self.done.is_set():
                        return
                    self.more.wait(SEND_WAIT_S)
                    self.more.clear()
                    continue
                batch = self._take()
            if not batch:
                continue
            outcome = self._post(batch)
            if outcome == "sent":
                batch, backoff, self.failing = [], SEND_BACKOFF_S[0], False
                if deadline is None and len(self.queue) < SEND_BATCH:
                    # The thread shares the interpreter with the run: between batches it leaves it to the
                    # run, so that a robot that keeps up sends a few POSTs a second, not one per event.
                    # A backlog of a whole batch or more goes on at once: a POST waits on the monitor
                    # with the interpreter released, and a backlog left at the end of the run is lost.
                    self.done.wait(SEND_PAUSE_S)
            elif outcome == "split":
                if len(batch) == 1:
                    self.dropped += 1
                    self.problem = "an event larger than the monitor takes"
                    batch = []
                else:
                    half = len(batch) // 2
                    for line in reversed(batch[half:]):
                        self.queue.appendleft(line)
                    batch = batch[:half]
            elif outcome == "stop":
                self.dropped += len(batch) + len(self.queue)
                self.queue.clear()
                return
            else:  # retry later
                self.failing = True
                if deadline is not None:
                    return
                self.done.wait(backoff)
                backoff = min(backoff * 2, SEND_BACKOFF_S[1])
            if deadline is not None and time.monotonic() > deadline:
                return

    def _take(self) -> list[str]:
        queue = self.queue
        take = queue.popleft
        batch = [take() for _ in range(min(len(queue), SEND_BATCH))]
        size = 0
        for index, line in enumerate(batch):
            size += len(line) + 1
            if size > SEND_BATCH_BYTES and index:  # over the byte cap: the rest goes back, in order
                queue.extendleft(reversed(batch[index:]))
                return batch[:index]
        return batch

    def _connect(self) -> Any:
        # here, not at the top: loading it costs `smdl run` a tenth of a second
        import http.client

        if self.connection is None:
            if self.scheme == "https":
                self.connection = http.client.HTTPSConnection(self.host, self.port, timeout=SEND_TIMEOUT_S)
            else:
                self.connection = http.client.HTTPConnection(self.host, self.port, timeout=SEND_TIMEOUT_S)
        return self.connection

    def _post(self, batch: list[str]) -> str:
        """Send one batch: ``sent``, ``retry``, ``split`` (too large) or ``stop`` (refused for good)."""
        data = ("\n".join(batch) + "\n").encode("utf-8", "backslashreplace")
        headers = {"Content-Type": "application/x-ndjson", "X-Smdl-Robot": self.robot}
        if self.run_id:
            headers["X-Smdl-Run"] = self.run_id
        if self.token:
            headers["Authorization"] = f"Bearer {self.token}"
        import http.client

        try:
            connection = self._connect()
            connection.request("POST", self.path, body=data, headers=headers)
            answer = connection.getresponse()
            text = answer.read(1024 * 1024)
            status = answer.status
        except (TimeoutError, OSError, http.client.HTTPException) as exc:
            if self.connection is not None:
                self.connection.close()
                self.connection = None
            self.problem = f"cannot reach it: {getattr(exc, 'strerror', None) or exc or type(exc).__name__}"
            return "retry"
        if status == 200:
            self.sent += len(batch)
            try:
                self.refused += len(json.loads(text).get("rejected") or ())
            except (ValueError, AttributeError, TypeError):
                pass
            return "sent"
        if status == 413:
            return "split"
        reason = _said(text) or answer.reason
        if status in (401, 403):
            self.given_up = f"it refused the token: {status} {reason}"
            return "stop"
        if 400 <= status < 500 and status not in (408, 429):
            self.given_up = f"it refused the events: {status} {reason}"
            return "stop"
        self.problem = f"it answered {status} {reason}"
        return "retry"


def _said(text: bytes) -> str | None:
    try:
        value = json.loads(text).get("error")
    except (ValueError, AttributeError, TypeError):
        return None
    return str(value)[:200] if value is not None else None


def default_robot_name() -> str:
    """``--robot``'s default: the host name."""
    return socket.gethostname() or os.environ.get("HOSTNAME") or "robot"
