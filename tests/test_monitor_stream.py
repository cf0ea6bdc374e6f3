"""The monitor's server-sent events (issue 14): a real uvicorn server in a thread, a real httpx client.

Every wait has a deadline far above what it needs; no test depends on how fast anything is.
"""

from __future__ import annotations

import json
import threading
import time

import pytest

pytest.importorskip("starlette")
pytest.importorskip("uvicorn")
httpx = pytest.importorskip("httpx")

from monitor_support import Stream, body, finished, serving, started, step  # noqa: E402

from smdl.monitor.app import create_app  # noqa: E402
from smdl.monitor.options import MonitorOptions  # noqa: E402
from smdl.store import open_store  # noqa: E402

ROBOT = {"X-Smdl-Robot": "bot"}


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    store = open_store(str(tmp_path_factory.mktemp("stream") / "runs.db"))
    app = create_app(store, MonitorOptions(ping_s=0.3, max_streams=6))
    with serving(app) as url:
        yield url, app
    store.close()


@pytest.fixture
def url(server):
    return server[0]


@pytest.fixture
def app(server):
    return server[1]


counter = iter(range(1_000_000))


@pytest.fixture
def run_id():
    return f"run{next(counter)}"


def post(url, *lines, run=None, robot="bot"):
    headers = {"X-Smdl-Robot": robot, **({"X-Smdl-Run": run} if run else {})}
    answer = httpx.post(url + "/api/events", content=body(*lines), headers=headers, timeout=30)
    assert answer.status_code == 200, answer.text
    return answer.json()


@pytest.fixture
def streams():
    opened = []

    def open_stream(address, headers=None):
        stream = Stream(address, headers)
        opened.append(stream)
        return stream

    yield open_stream
    for stream in opened:
        stream.close()


def test_a_stream_sends_the_stored_events_then_the_live_ones(url, run_id, streams):
    post(url, started(run_id), step(1, "A", "B"), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream")
    stream.wait(lambda s: s.seqs() == [0, 1])
    post(url, step(2, "B", "A"), step(3, "A", "B"), run=run_id)
    stream.wait(lambda s: s.seqs() == [0, 1, 2, 3])
    assert [e["seq"] for e in stream.events()] == [0, 1, 2, 3]
    assert stream.events()[2]["state"] == "B"


def test_last_event_id_sends_only_what_came_after(url, run_id, streams):
    post(url, started(run_id), step(1, "A", "B"), step(2, "B", "A"), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream", {"Last-Event-ID": "1"})
    stream.wait(lambda s: s.seqs() == [2])
    post(url, step(3, "A", "B"), run=run_id)
    stream.wait(lambda s: s.seqs() == [2, 3])


def test_a_bad_last_event_id_sends_everything(url, run_id, streams):
    post(url, started(run_id), step(1, "A", "B"), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream", {"Last-Event-ID": "x1"})
    stream.wait(lambda s: s.seqs() == [0, 1])


def test_a_retried_post_sends_nothing_twice(url, run_id, streams):
    post(url, started(run_id), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream")
    stream.wait(lambda s: s.seqs() == [0])
    for _ in range(3):
        post(url, step(1, "A", "B"), run=run_id)
    post(url, step(2, "B", "A"), run=run_id)
    stream.wait(lambda s: 2 in s.seqs())
    assert stream.seqs() == [0, 1, 2]


def test_a_late_arrival_fills_its_gap_on_the_stream(url, run_id, streams):
    post(url, started(run_id), step(1, "A", "B"), step(4, "B", "A"), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream")
    stream.wait(lambda s: s.seqs() == [0, 1, 4])
    post(url, step(3, "A", "B"), run=run_id)
    stream.wait(lambda s: s.seqs() == [0, 1, 4, 3])
    post(url, step(2, "B", "A"), step(5, "A", "B"), run=run_id)
    stream.wait(lambda s: sorted(s.seqs()) == [0, 1, 2, 3, 4, 5])
    assert len(stream.seqs()) == 6


def test_an_idle_stream_is_pinged(url, run_id, streams):
    post(url, started(run_id), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream")
    stream.wait(lambda s: ": ping" in s.comments)


def test_a_stream_answers_as_event_stream_uncached(url, run_id):
    post(url, started(run_id), run=run_id)
    with httpx.stream("GET", f"{url}/api/runs/{run_id}/stream", timeout=30) as answer:
        assert answer.headers["content-type"].startswith("text/event-stream")
        assert answer.headers["cache-control"] == "no-cache"
        assert answer.headers["x-accel-buffering"] == "no"


def test_events_another_process_stored_reach_the_stream_through_the_hub(url, app, run_id, streams):
    """What the PostgreSQL store's LISTEN/NOTIFY does: events stored elsewhere, the hub told from a thread."""
    post(url, started(run_id), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream")
    stream.wait(lambda s: s.seqs() == [0])
    store = app.state.store
    store.ingest([step(1, "A", "B").encode()], "bot", run_id=run_id)  # not through HTTP: nobody told yet

    def notify():
        app.state.hub.notify({run_id: [1]})

    thread = threading.Thread(target=notify)
    thread.start()
    thread.join()
    stream.wait(lambda s: s.seqs() == [0, 1])


def test_the_fleet_stream_says_started_state_and_finished(url, run_id, streams):
    fleet = streams(f"{url}/api/stream")
    fleet.wait(lambda s: s.response.status_code == 200)
    post(url, started(run_id), run=run_id)

    def changes(s):
        return [m for m in s.messages if m.get("event") == "run" and f'"{run_id}"' in m["data"]]

    fleet.wait(lambda s: len(changes(s)) >= 1)
    post(url, step(1, "A", "B"), run=run_id)
    fleet.wait(lambda s: len(changes(s)) >= 2)
    post(url, finished(run_id, seq=2), run=run_id)
    fleet.wait(lambda s: len(changes(s)) >= 3)
    seen = [json.loads(m["data"]) for m in changes(fleet)]
    assert [item["change"] for item in seen] == ["started", "state", "finished"]
    assert seen[1]["run"]["state"] == "B" and seen[2]["run"]["result"] == "FINISHED"


def test_streams_are_capped(url, app, run_id, streams):
    post(url, started(run_id), run=run_id)
    hub = app.state.hub
    opened = []
    while hub.clients < hub.max_clients:
        stream = streams(f"{url}/api/runs/{run_id}/stream")
        opened.append(stream)
        stream.wait(lambda s: s.seqs() == [0])
    refused = httpx.get(f"{url}/api/runs/{run_id}/stream", timeout=30)
    assert refused.status_code == 503 and "too many streams" in refused.json()["error"]
    for stream in opened:
        stream.close()
    deadline = time.monotonic() + 30
    while hub.clients >= hub.max_clients and time.monotonic() < deadline:
        time.sleep(0.05)
    assert hub.clients < hub.max_clients  # a closed stream gives its place back


def test_a_body_with_a_carriage_return_between_tokens_stays_one_message(url, run_id, streams):
    post(url, started(run_id), run=run_id)
    stream = streams(f"{url}/api/runs/{run_id}/stream")
    stream.wait(lambda s: s.seqs() == [0])
    post(url, '{"event": "warning",\r"seq": 1, "stamp": 1.0, "state": "A", "message": "m"}', run=run_id)
    stream.wait(lambda s: s.seqs() == [0, 1])
    assert stream.events()[1]["message"] == "m"
