"""Helpers of the monitor's tests: a real server in a thread or a process, an SSE reader, events."""

from __future__ import annotations

import contextlib
import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

TESTS = Path(__file__).resolve().parent.parent


def started(run_id="r1", seq=0, stamp=100.0, sm_id="M", initial="A"):
    return json.dumps({"event": "started", "seq": seq, "stamp": stamp, "run_id": run_id, "sm_id": sm_id,
                       "initial": initial, "transitions": [{"source": "A", "target": "B", "name": "ok"}]})


def step(seq, state, target, outcome="ok", stamp=None):
    return json.dumps({"event": "transition", "seq": seq, "stamp": stamp if stamp is not None else 100.0 + seq,
                       "state": state, "outcome": outcome, "target": target})


def finished(run_id="r1", seq=9, result="FINISHED", outcome="DONE", stamp=200.0, sm_id="M"):
    return json.dumps({"event": "finished", "seq": seq, "stamp": stamp, "run_id": run_id, "sm_id": sm_id,
                       "state": "B", "outcome": outcome, "result": result, "duration_s": 1.0, "message": None,
                       "userdata": {}})


def body(*lines: str) -> bytes:
    return ("\n".join(lines) + "\n").encode()


@contextlib.contextmanager
def serving(app) -> Iterator[str]:
    """``app`` served by uvicorn in a thread on a free loopback port; yields its base URL, stops it after."""
    import uvicorn

    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(64)
    port = sock.getsockname()[1]
    config = uvicorn.Config(app, log_level="warning", lifespan="on", timeout_graceful_shutdown=1)
    server = uvicorn.Server(config)
    server.install_signal_handlers = lambda: None  # type: ignore[method-assign]  # not the main thread
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started and thread.is_alive() and time.monotonic() < deadline:
        time.sleep(0.01)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        server.should_exit = True
        thread.join(15)
        sock.close()


class Stream:
    """An SSE stream read line by line in a thread, so a test can wait for messages with a deadline."""

    def __init__(self, url: str, headers: dict | None = None) -> None:
        import httpx

        self.client = httpx.Client(timeout=httpx.Timeout(60.0, connect=10.0))
        self.context = self.client.stream("GET", url, headers=headers or {})
        self.response = self.context.__enter__()
        self.messages: list[dict] = []
        self.comments: list[str] = []
        self.lock = threading.Condition()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        current: dict = {}
        try:
            for line in self.response.iter_lines():
                with self.lock:
                    if line == "":
                        if current:
                            self.messages.append(current)
                            current = {}
                        self.lock.notify_all()
                    elif line.startswith(":"):
                        self.comments.append(line)
                        self.lock.notify_all()
                    else:
                        name, _, value = line.partition(":")
                        value = value[1:] if value.startswith(" ") else value
                        if name == "data":
                            current["data"] = current["data"] + "\n" + value if "data" in current else value
                        else:
                            current[name] = value
        except Exception:  # noqa: BLE001 -- the stream was closed by the test
            pass

    def wait(self, predicate, timeout_s: float = 30.0):
        """Wait until ``predicate(self)`` holds (AssertionError after ``timeout_s``)."""
        deadline = time.monotonic() + timeout_s
        with self.lock:
            while not predicate(self):
                left = deadline - time.monotonic()
                assert left > 0, f"gave up waiting; messages so far: {self.messages[-5:]}"
                self.lock.wait(min(left, 0.5))

    def events(self) -> list[dict]:
        return [json.loads(m["data"]) for m in self.messages if "data" in m and m.get("event") is None]

    def seqs(self) -> list[int]:
        return [int(m["id"]) for m in self.messages if "id" in m]

    def close(self) -> None:
        self.response.close()
        self.client.close()


SERVING = re.compile(r"serving http://127\.0\.0\.1:(\d+)/")


class MonitorProcess:
    """A real ``smdl monitor`` process on a free loopback port (``--port 0``, read from its stderr)."""

    def __init__(self, *args: str, env: dict | None = None) -> None:
        self.args = args
        self.proc = subprocess.Popen([sys.executable, "-m", "smdl", "monitor", "--port", "0", *args],
                                     stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True,
                                     env={**os.environ, **(env or {})})
        self.url = ""
        self.said: list[str] = []
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stderr], [], [], 1.0)
            if not ready:
                if self.proc.poll() is not None:
                    break
                continue
            line = self.proc.stderr.readline()
            if not line:
                break
            self.said.append(line)
            match = SERVING.search(line)
            if match:
                self.url = f"http://127.0.0.1:{match.group(1)}"
                break
        if not self.url:
            self.stop()
            raise AssertionError(f"the monitor did not start: {''.join(self.said)}")
        self._drain = threading.Thread(target=self._keep_reading, daemon=True)
        self._drain.start()

    def _keep_reading(self) -> None:
        assert self.proc.stderr is not None
        for line in self.proc.stderr:
            self.said.append(line)

    @property
    def port(self) -> int:
        return int(self.url.rpartition(":")[2])

    def kill(self) -> None:
        """``kill -9``."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(30)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)

    def __enter__(self) -> MonitorProcess:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def get_json(url: str, headers: dict | None = None):
    import httpx

    return httpx.get(url, headers=headers or {}, timeout=30).json()


def wait_for(predicate, timeout_s: float = 60.0, what: str = "the condition"):
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        assert time.monotonic() < deadline, f"gave up waiting for {what}"
        time.sleep(0.05)
