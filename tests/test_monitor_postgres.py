"""Two ``smdl monitor`` processes on one PostgreSQL database (issue 14, fleets): events POSTed to
the first appear live on the second's SSE streams, through the store's LISTEN/NOTIFY.

Real processes on free loopback ports, a throwaway cluster (tests/store_support/postgres.py),
the HTTP API through the standard library's client. Slow (two servers and a cluster) but for
an in-process smoke test of the wiring.
"""

from __future__ import annotations

import json
import queue
import re
import subprocess
import sys
import threading
import time
import urllib.request

import pytest

pytest.importorskip("starlette", reason="smdl monitor needs the extra smdl-robot[monitor]")
pytest.importorskip("uvicorn", reason="smdl monitor needs the extra smdl-robot[monitor]")

slow = pytest.mark.slow


def line(**fields) -> str:
    return json.dumps(fields)


def started(run_id, seq=0):
    return line(event="started", seq=seq, stamp=100.0, run_id=run_id, sm_id="M", initial="A", transitions=[])


def step(run_id, seq, state="A", target="B"):
    return line(event="transition", seq=seq, stamp=100.0 + seq, run_id=run_id, state=state, outcome="ok",
                target=target, duration_s=0.1)


def finished(run_id, seq):
    return line(event="finished", seq=seq, stamp=200.0, run_id=run_id, sm_id="M", state="B", outcome="DONE",
                result="FINISHED", duration_s=1.0, message=None, userdata={})


class Monitor:
    """A real `smdl monitor --port 0` process; ``url`` once it says where it serves."""

    def __init__(self, store_url: str) -> None:
        self.process = subprocess.Popen([sys.executable, "-m", "smdl", "monitor", "--store", store_url, "--port", "0"],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        self.url = ""
        deadline = time.monotonic() + 60
        assert self.process.stderr is not None
        while not self.url:
            text = self.process.stderr.readline()
            assert text or self.process.poll() is None, "smdl monitor exited before it served"
            found = re.search(r"serving (http://[^/\s]+)/", text)
            if found:
                self.url = found.group(1)
            assert time.monotonic() < deadline, "smdl monitor did not say where it serves"
        threading.Thread(target=self.process.stderr.read, daemon=True).start()  # keep its pipe from filling

    def post(self, *lines: str, robot: str = "bot") -> dict:
        request = urllib.request.Request(f"{self.url}/api/events", data="\n".join(lines).encode() + b"\n",
                                         headers={"X-Smdl-Robot": robot, "Content-Type": "application/x-ndjson"})
        with urllib.request.urlopen(request, timeout=30) as answer:
            return json.loads(answer.read())

    def get(self, path: str):
        with urllib.request.urlopen(f"{self.url}{path}", timeout=30) as answer:
            return json.loads(answer.read())

    def stream(self, path: str) -> queue.Queue:
        """The ``(id, data)`` messages of an SSE stream, read by a thread of their own into a queue."""
        messages: queue.Queue = queue.Queue()
        answer = urllib.request.urlopen(f"{self.url}{path}", timeout=60)

        def reading():
            current: dict = {}
            try:
                for raw in answer:
                    text = raw.decode().rstrip("\n")
                    if not text:
                        if "data" in current:
                            messages.put((current.get("id"), current["data"]))
                        current = {}
                    elif not text.startswith(":") and ":" in text:
                        field, _, value = text.partition(":")
                        current[field] = value.lstrip(" ")
            except Exception:  # noqa: BLE001 -- the server stopped or the test closed the stream: the end of it
                pass

        threading.Thread(target=reading, daemon=True).start()
        self.streams = [*getattr(self, "streams", []), answer]
        return messages

    def stop(self) -> None:
        self.process.terminate()
        try:
            self.process.wait(20)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait(20)
        for answer in getattr(self, "streams", []):  # after the server: their readers have seen the end
            answer.close()


@pytest.fixture
def monitors(postgres_url):
    started_ones: list[Monitor] = []
    try:
        started_ones.append(Monitor(postgres_url))
        started_ones.append(Monitor(postgres_url))
        yield started_ones
    finally:
        for monitor in started_ones:
            monitor.stop()


def take(messages: queue.Queue, count: int, within_s: float = 30.0) -> list:
    got, deadline = [], time.monotonic() + within_s
    while len(got) < count:
        try:
            got.append(messages.get(timeout=max(0.01, deadline - time.monotonic())))
        except queue.Empty:
            break
    return got


def test_smoke_the_monitor_hub_hears_what_another_process_stores(postgres_url):
    from starlette.testclient import TestClient

    from smdl.monitor.app import create_app
    from smdl.store import open_store

    with open_store(postgres_url) as mine, open_store(postgres_url) as theirs:
        app = create_app(mine)
        with TestClient(app) as client:
            told: list = []
            app.state.hub._deliver = told.append  # what the streams would be told, on the server's loop
            client.post("/api/events", content=started("own").encode(), headers={"X-Smdl-Robot": "bot"})
            theirs.ingest([started("r1"), step("r1", 1)], "bot")
            deadline = time.monotonic() + 20
            while {"r1": (0, 1)} not in told and time.monotonic() < deadline:
                client.get("/healthz")  # the loop runs while the client waits on it
                time.sleep(0.02)
            assert {"r1": (0, 1)} in told
            # its own POST told the hub once, from the ingest; the listener skipped the NOTIFY of it (which
            # came before r1's: notifications arrive in commit order)
            assert sum("own" in item for item in told) == 1


@slow
def test_events_posted_to_one_monitor_are_pushed_live_by_the_other(monitors):
    first, second = monitors
    assert second.get("/healthz")["store"] == "postgresql"
    assert first.post(started("r1"))["stored"] == 1
    live = second.stream("/api/runs/r1/stream")
    fleet = second.stream("/api/stream")
    (opening,) = take(live, 1)
    assert opening[0] == "0"  # what was stored before the stream opened
    for seq in range(1, 6):  # one POST per step, as a robot's sender does
        assert first.post(step("r1", seq, target=f"S{seq}"))["stored"] == 1
    assert first.post(finished("r1", 6))["stored"] == 1
    pushed = take(live, 6)
    assert [seq for seq, _ in pushed] == ["1", "2", "3", "4", "5", "6"]  # each once, in order
    assert [json.loads(data)["event"] for _, data in pushed] == ["transition"] * 5 + ["finished"]
    assert take(fleet, 1), "the second monitor's fleet stream heard nothing"
    assert second.get("/api/runs/r1")["result"] == "FINISHED"


@slow
def test_both_monitors_push_every_run_whichever_received_it(monitors):
    first, second = monitors
    first.post(started("a"))
    second.post(started("b"), robot="other")
    streams = {(monitor.url, run_id): monitor.stream(f"/api/runs/{run_id}/stream")
               for monitor in monitors for run_id in ("a", "b")}
    assert all(take(messages, 1) for messages in streams.values())  # the started events, from the store
    for seq in range(1, 4):
        first.post(step("a", seq))
        second.post(step("b", seq), robot="other")
    for (_, run_id), messages in streams.items():
        assert [seq for seq, _ in take(messages, 3)] == ["1", "2", "3"], run_id
    # a retried POST stores nothing and pushes nothing twice
    assert first.post(step("a", 3))["duplicates"] == 1
    assert take(streams[(second.url, "a")], 1, within_s=1.0) == []
