"""The sender of ``--monitor`` (smdl/runtime/send.py) against a scripted HTTP server in a thread:
batches, retries, refusals, the body cap, the bounded queue, and the one warning at the end."""

from __future__ import annotations

import http.server
import json
import threading
import time

import pytest

from smdl.runtime import send
from smdl.runtime.send import MonitorProblem, MonitorSender, monitor_target, monitor_token


class Script(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def do_POST(self):  # noqa: N802 -- the standard library's name
        server = self.server
        data = self.rfile.read(int(self.headers["Content-Length"]))
        lines = [line for line in data.split(b"\n") if line]
        with server.lock:
            status = server.answers.pop(0) if server.answers else 200
            server.seen.append((status, dict(self.headers), lines))
        if status == 200:
            server.stored.extend(json.loads(line)["seq"] for line in lines)
            answer = {"stored": len(lines), "duplicates": 0, "conflicts": 0, "rejected": []}
        else:
            answer = {"error": f"scripted {status}"}
        payload = json.dumps(answer).encode()
        self.send_response(status)
        self.send_header("Content-Length", str(len(payload)))
        self.end_headers()
        self.wfile.write(payload)

    def log_message(self, *args):
        pass


@pytest.fixture
def server():
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Script)
    httpd.lock = threading.Lock()
    httpd.answers, httpd.seen, httpd.stored = [], [], []
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield httpd
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(autouse=True)
def quick(monkeypatch):
    monkeypatch.setattr(send, "SEND_BACKOFF_S", (0.01, 0.05))
    monkeypatch.setattr(send, "SEND_PAUSE_S", 0.01)
    monkeypatch.setattr(send, "SEND_CLOSE_MIN_S", 20.0)  # the end of a run may take its time here
    monkeypatch.setattr(send, "SEND_CLOSE_S", 20.0)


def url(server):
    return f"http://127.0.0.1:{server.server_address[1]}"


def events(count, run_id="r1"):
    out = [{"event": "started", "seq": 0, "stamp": 1.0, "run_id": run_id, "sm_id": "M", "initial": "A",
            "transitions": []}]
    out += [{"event": "transition", "seq": seq, "stamp": 1.0 + seq, "state": "A", "outcome": "ok", "target": "A"}
            for seq in range(1, count)]
    return out


def test_every_event_is_sent_once_in_order_with_the_robot_and_run_headers(server):
    sender = MonitorSender(url(server), "rosie", token="t0ken")
    for event in events(50):
        sender(event)
    assert sender.close() is None
    assert server.stored == list(range(50))
    _, headers, _ = server.seen[0]
    assert headers["X-Smdl-Robot"] == "rosie" and headers["X-Smdl-Run"] == "r1"
    assert headers["Authorization"] == "Bearer t0ken"


def test_the_line_the_events_file_wrote_is_sent_as_it_is(server):
    sender = MonitorSender(url(server), "rosie")
    sender.offer(events(1)[0], '{"event": "started", "seq": 0, "stamp": 1.0, "run_id": "r1", "sm_id": "M"}')
    assert sender.close() is None
    assert server.seen[0][2] == [b'{"event": "started", "seq": 0, "stamp": 1.0, "run_id": "r1", "sm_id": "M"}']


def test_batches_are_capped(server, monkeypatch):
    monkeypatch.setattr(send, "SEND_BATCH", 7)
    sender = MonitorSender(url(server), "rosie")
    for event in events(30):
        sender(event)
    assert sender.close() is None
    assert server.stored == list(range(30)) and max(len(lines) for _, _, lines in server.seen) <= 7


def test_a_backlog_goes_on_without_the_pause_and_a_robot_that_keeps_up_pauses(server, monkeypatch):
    monkeypatch.setattr(send, "SEND_BATCH", 10)
    monkeypatch.setattr(send, "SEND_PAUSE_S", 30.0)  # a pause would outlast the test
    sender = MonitorSender(url(server), "rosie")
    for event in events(45):  # four whole batches and a part, queued faster than they go
        sender(event)
    deadline = time.monotonic() + 20
    while len(server.stored) < 40 and time.monotonic() < deadline:  # the run goes on: close() is not called
        time.sleep(0.01)
    assert server.stored[:40] == list(range(40))  # batch after batch, no pause while a whole batch waits
    time.sleep(0.3)
    assert len(server.seen) <= 5  # the part left is less than a batch: the sender pauses before it
    assert sender.close() is None and server.stored == list(range(45))


def test_a_monitor_answering_503_gets_the_batch_again(server):
    server.answers = [503, 502, 500]
    sender = MonitorSender(url(server), "rosie")
    for event in events(10):
        sender(event)
    deadline = time.monotonic() + 30  # the run goes on meanwhile: the sender retries with backoff
    while len(server.stored) < 10 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert sender.close() is None
    assert server.stored == list(range(10))  # each once, in order
    assert [status for status, _, _ in server.seen] == [503, 502, 500, 200]


def test_a_monitor_still_failing_at_the_end_of_the_run_is_not_waited_for(server):
    server.answers = [503] * 1000
    sender = MonitorSender(url(server), "rosie")
    for event in events(10):
        sender(event)
    deadline = time.monotonic() + 30
    while not server.seen and time.monotonic() < deadline:
        time.sleep(0.01)
    warning = sender.close()
    assert "10 of 10 event(s) could not be sent" in warning and "it answered 503" in warning
    assert not sender.thread.is_alive()


def test_a_refused_token_stops_sending_and_is_said_once(server):
    server.answers = [401]
    sender = MonitorSender(url(server), "rosie", token="wrong", events_file="run.jsonl")
    for event in events(10):
        sender(event)
    warning = sender.close()
    assert server.stored == []
    assert warning.startswith("smdl: warning: 10 of 10 event(s) could not be sent")
    assert "refused the token: 401 scripted 401" in warning and "`smdl runs import run.jsonl`" in warning
    assert "\n" not in warning


def test_another_refusal_stops_sending_too(server):
    server.answers = [400]
    sender = MonitorSender(url(server), "rosie")
    for event in events(3):
        sender(event)
    warning = sender.close()
    assert "refused the events: 400" in warning and "run with --events FILE" in warning


def test_a_batch_over_the_body_cap_is_halved(server):
    server.answers = [413, 413]
    sender = MonitorSender(url(server), "rosie")
    for event in events(8):
        sender(event)
    assert sender.close() is None
    assert sorted(server.stored) == list(range(8))
    assert [len(lines) for status, _, lines in server.seen[:3]] == [8, 4, 2]


def test_one_event_alone_over_the_cap_is_dropped_and_said(server):
    server.answers = [413]
    sender = MonitorSender(url(server), "rosie")
    sender(events(1)[0])
    warning = sender.close()
    assert "1 of 1 event(s)" in warning and "larger than the monitor takes" in warning


def test_a_full_queue_drops_new_events_and_counts_them(monkeypatch):
    sender = MonitorSender("http://127.0.0.1:9", "rosie", queue_max=5)  # nobody listens there
    for event in events(12):
        sender(event)
    assert sender.dropped >= 7
    warning = sender.close()
    assert "12 of 12 event(s) could not be sent" in warning


def test_a_monitor_down_says_why(monkeypatch):
    sender = MonitorSender("http://127.0.0.1:9", "rosie")
    sender(events(1)[0])
    assert "cannot reach it" in sender.close()


def test_nothing_to_send_says_nothing(server):
    assert MonitorSender(url(server), "rosie").close() is None
    assert server.seen == []


@pytest.mark.parametrize("address, target", [
    ("http://m:8765", ("http", "m", 8765, "/api/events")),
    ("http://m:8765/", ("http", "m", 8765, "/api/events")),
    ("https://m/monitor", ("https", "m", 443, "/monitor/api/events")),
    ("http://[::1]:1", ("http", "::1", 1, "/api/events")),
])
def test_monitor_addresses(address, target):
    assert monitor_target(address) == target


@pytest.mark.parametrize("address", ["", "m:8765", "ftp://m", "http://", "http://m:x", "http://u:p@m",
                                     "http://m/?q=1"])
def test_what_is_not_a_monitor_address(address):
    with pytest.raises(MonitorProblem):
        monitor_target(address)


def test_the_token_is_the_first_line_of_its_file(tmp_path):
    path = tmp_path / "token"
    path.write_text("  abc  \nsecond\n")
    assert monitor_token(str(path)) == "abc" and monitor_token(None) is None
    path.write_text("\n")
    with pytest.raises(MonitorProblem, match="is empty"):
        monitor_token(str(path))
    with pytest.raises(MonitorProblem, match="cannot read it"):
        monitor_token(str(tmp_path / "absent"))


def test_a_run_without_monitor_loads_no_http_client():
    import subprocess
    import sys

    probe = "import sys, smdl.runtime.driver; print(sorted(m for m in sys.modules if m.startswith(('http', 'ssl'))))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert done.stdout.strip() == "[]", done.stderr
