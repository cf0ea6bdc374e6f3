"""The monitor's HTTP API (issue 14, docs/commands/monitor.md) through starlette's TestClient."""

from __future__ import annotations

import json
import warnings

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx")

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette 1.x's note that it prefers httpx2
    from starlette.testclient import TestClient

from smdl.monitor.app import create_app, session_value
from smdl.monitor.options import MonitorOptions
from smdl.store import open_store

ROBOT = {"X-Smdl-Robot": "bot"}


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


@pytest.fixture
def make(tmp_path):
    opened = []

    def make_client(**options):
        store = open_store(str(tmp_path / f"runs{len(opened)}.db"))
        client = TestClient(create_app(store, MonitorOptions(**options)))
        client.__enter__()
        opened.append((client, store))
        return client

    yield make_client
    for client, store in opened:
        client.__exit__(None, None, None)
        store.close()


@pytest.fixture
def client(make):
    return make()


def test_healthz_names_the_store(client):
    answer = client.get("/healthz")
    assert answer.status_code == 200 and answer.json()["store"] == "sqlite" and answer.json()["ok"] is True


def test_a_batch_is_stored_and_a_retry_stores_nothing_twice(client):
    batch = body(started(), step(1, "A", "B"), finished(seq=2))
    first = client.post("/api/events", content=batch, headers=ROBOT).json()
    assert (first["stored"], first["duplicates"], first["rejected"]) == (3, 0, [])
    again = client.post("/api/events", content=batch, headers=ROBOT).json()
    assert (again["stored"], again["duplicates"], again["rejected"]) == (0, 3, [])
    assert [e["seq"] for e in client.get("/api/runs/r1/events").json()] == [0, 1, 2]


def test_a_bad_line_never_drops_the_good_ones_beside_it(client):
    answer = client.post("/api/events", content=body(started(), "{not json", step(1, "A", "B"), "[1]"),
                         headers=ROBOT).json()
    assert answer["stored"] == 2
    assert [r["line"] for r in answer["rejected"]] == [2, 4]
    assert all(isinstance(r["reason"], str) and r["reason"] for r in answer["rejected"])


def test_runs_are_listed_newest_first_and_filtered(client):
    client.post("/api/events", content=body(started("a", stamp=10), finished("a", seq=1, result="FAILED")),
                headers=ROBOT)
    client.post("/api/events", content=body(started("b", stamp=20, sm_id="N")), headers={"X-Smdl-Robot": "two"})
    assert [r["run_id"] for r in client.get("/api/runs").json()] == ["b", "a"]
    assert [r["run_id"] for r in client.get("/api/runs?robot=two").json()] == ["b"]
    assert [r["run_id"] for r in client.get("/api/runs?sm_id=M").json()] == ["a"]
    assert [r["run_id"] for r in client.get("/api/runs?result=FAILED").json()] == ["a"]
    assert [r["run_id"] for r in client.get("/api/runs?limit=1").json()] == ["b"]


def test_one_run_has_its_row_and_started_structure(client):
    client.post("/api/events", content=body(started(), step(1, "A", "B")), headers=ROBOT)
    run = client.get("/api/runs/r1").json()
    assert run["robot"] == "bot" and run["state"] == "B" and run["last_seq"] == 1
    assert run["started"]["transitions"] == [{"source": "A", "target": "B", "name": "ok"}]
    assert client.get("/api/runs/nope").status_code == 404
    assert client.get("/api/runs/nope").json() == {"error": "no such run"}


def test_events_after_a_seq(client):
    client.post("/api/events", content=body(started(), step(1, "A", "B"), step(2, "B", "A")), headers=ROBOT)
    assert [e["seq"] for e in client.get("/api/runs/r1/events?after=1").json()] == [2]
    assert client.get("/api/runs/r1/events?after=x").status_code == 400


def test_a_token_is_asked_for_when_set(make):
    client = make(token="s3cret-token-of-some-length")
    assert client.get("/healthz").status_code == 200
    refused = client.post("/api/events", content=body(started()), headers=ROBOT)
    assert refused.status_code == 401 and "error" in refused.json()
    ok = client.post("/api/events", content=body(started()),
                     headers={**ROBOT, "Authorization": "Bearer s3cret-token-of-some-length"})
    assert ok.status_code == 200 and ok.json()["stored"] == 1
    client.cookies.set("smdl_session", session_value("s3cret-token-of-some-length"))
    assert client.get("/api/runs").status_code == 200
