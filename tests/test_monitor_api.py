"""The monitor's HTTP API (issue 14, docs/commands/monitor.md) through starlette's TestClient."""

from __future__ import annotations

import warnings

import pytest

pytest.importorskip("starlette")
pytest.importorskip("httpx")

with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # starlette 1.x's note that it prefers httpx2
    from starlette.testclient import TestClient

from monitor_support import body, finished, started, step

from smdl.monitor.app import create_app, session_value
from smdl.monitor.options import MonitorOptions
from smdl.store import open_store

ROBOT = {"X-Smdl-Robot": "bot"}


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


TOKEN = "s3cret-token-of-some-length"


# -- ingest: caps and headers ------------------------------------------------------------------------


def test_a_body_over_the_cap_is_413_and_stores_nothing(make):
    client = make(max_body=2048)
    big = body(started(), *[step(i, "A", "B") for i in range(1, 40)])
    assert len(big) > 2048
    answer = client.post("/api/events", content=big, headers=ROBOT)
    assert answer.status_code == 413 and "error" in answer.json()
    assert client.get("/api/runs").json() == []


def test_a_chunked_body_over_the_cap_is_413_too(make):
    client = make(max_body=2048)

    def chunks():
        for _ in range(10):
            yield b"x" * 1000

    answer = client.post("/api/events", content=chunks(), headers=ROBOT)
    assert answer.status_code == 413


def test_a_body_under_the_cap_is_taken(make):
    client = make(max_body=4096)
    answer = client.post("/api/events", content=body(started(), step(1, "A", "B")), headers=ROBOT)
    assert answer.status_code == 200 and answer.json()["stored"] == 2


@pytest.mark.parametrize("headers, why", [
    ({}, "must name the robot"),
    ({"X-Smdl-Robot": ""}, "1-128 printable"),
    ({"X-Smdl-Robot": "r" * 129}, "1-128 printable"),
    ({"X-Smdl-Robot": "bad\tname"}, "1-128 printable"),
])
def test_the_robot_header_is_needed_and_capped(client, headers, why):
    answer = client.post("/api/events", content=body(started()), headers=headers)
    assert answer.status_code == 400 and why in answer.json()["error"]
    assert client.get("/api/runs").json() == []


def test_a_robot_name_of_the_cap_is_taken(client):
    answer = client.post("/api/events", content=body(started()), headers={"X-Smdl-Robot": "r" * 128})
    assert answer.json()["stored"] == 1
    assert client.get("/api/runs").json()[0]["robot"] == "r" * 128


def test_a_batch_from_the_middle_of_a_run_names_its_run_in_a_header(client):
    client.post("/api/events", content=body(started()), headers=ROBOT)
    alone = client.post("/api/events", content=body(step(1, "A", "B")), headers=ROBOT).json()
    assert alone["stored"] == 0 and "no `run_id`" in alone["rejected"][0]["reason"]
    named = client.post("/api/events", content=body(step(1, "A", "B")), headers={**ROBOT, "X-Smdl-Run": "r1"})
    assert named.json()["stored"] == 1
    assert client.get("/api/runs/r1").json()["state"] == "B"


def test_a_second_robot_cannot_write_into_another_robots_run(client):
    client.post("/api/events", content=body(started()), headers=ROBOT)
    answer = client.post("/api/events", content=body(step(1, "A", "B")),
                         headers={"X-Smdl-Robot": "intruder", "X-Smdl-Run": "r1"}).json()
    assert answer["stored"] == 0 and "belongs to robot 'bot'" in answer["rejected"][0]["reason"]
    assert [e["seq"] for e in client.get("/api/runs/r1/events").json()] == [0]


def test_a_seq_sent_again_with_another_body_keeps_the_first_and_is_counted(client):
    client.post("/api/events", content=body(started(), step(1, "A", "B")), headers=ROBOT)
    answer = client.post("/api/events", content=body(started(), step(1, "A", "A")), headers=ROBOT).json()
    assert (answer["stored"], answer["duplicates"], answer["conflicts"]) == (0, 1, 1)
    assert client.get("/api/runs/r1/events?after=0").json()[0]["target"] == "B"
    assert client.get("/healthz").json()["conflicts"] == 1


def test_a_compressed_body_is_refused_with_a_reason(client):
    answer = client.post("/api/events", content=b"\x1f\x8b", headers={**ROBOT, "Content-Encoding": "gzip"})
    assert answer.status_code == 415 and "Content-Encoding" in answer.json()["error"]


def test_events_are_not_taken_from_a_page_of_another_site(client):
    answer = client.post("/api/events", content=body(started()), headers={**ROBOT, "Origin": "http://evil.example"})
    assert answer.status_code == 403 and "another site" in answer.json()["error"]
    assert client.get("/api/runs").json() == []


def test_only_get_and_post_where_documented(client):
    assert client.get("/api/events").status_code == 405
    assert client.post("/api/runs").status_code == 405


# -- reading ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("query", ["limit=0", "limit=x", "limit=-1", "limit=100001", "robot=" + "r" * 300])
def test_bad_run_queries_are_400_with_a_reason(client, query):
    answer = client.get("/api/runs?" + query)
    assert answer.status_code == 400 and answer.json()["error"]


@pytest.mark.parametrize("query", ["after=x", "after=-2", "after=1.5", "limit=0"])
def test_bad_event_queries_are_400_with_a_reason(client, query):
    client.post("/api/events", content=body(started()), headers=ROBOT)
    answer = client.get("/api/runs/r1/events?" + query)
    assert answer.status_code == 400 and answer.json()["error"]


def test_events_of_an_unknown_run_are_404(client):
    assert client.get("/api/runs/nope/events").status_code == 404
    assert client.get("/api/runs/nope/stream").status_code == 404


def test_events_come_in_seq_order_whatever_the_order_they_came_in(client):
    client.post("/api/events", content=body(started(), step(3, "A", "B")), headers=ROBOT)
    client.post("/api/events", content=body(step(2, "B", "A"), step(1, "A", "B")), headers={**ROBOT, "X-Smdl-Run": "r1"})
    assert [e["seq"] for e in client.get("/api/runs/r1/events").json()] == [0, 1, 2, 3]
    assert [e["seq"] for e in client.get("/api/runs/r1/events?after=0&limit=2").json()] == [1, 2]


def test_a_run_shows_its_gaps(client):
    client.post("/api/events", content=body(started(), step(1, "A", "B"), step(4, "B", "A")), headers=ROBOT)
    assert client.get("/api/runs/r1").json()["gaps"] == [[2, 3]]


def test_a_running_run_says_when_it_last_sent(client):
    client.post("/api/events", content=body(started(), step(1, "A", "B", stamp=150.5)), headers=ROBOT)
    assert client.get("/api/runs").json()[0]["last_stamp"] == 150.5
    client.post("/api/events", content=body(finished(seq=2)), headers=ROBOT)
    run = client.get("/api/runs").json()[0]
    assert run["result"] == "FINISHED" and "last_stamp" not in run


def test_hostile_names_come_back_as_json_text(client):
    hostile = '<script>alert(1)</script>"><img src=x onerror=alert(2)>\u202e'
    client.post("/api/events", content=body(started(sm_id=hostile)), headers={"X-Smdl-Robot": "bot<b>"})
    answer = client.get("/api/runs")
    assert answer.headers["content-type"].startswith("application/json")
    assert answer.json()[0]["sm_id"] == hostile and answer.json()[0]["robot"] == "bot<b>"


def test_every_answer_carries_the_security_headers(client):
    for answer in (client.get("/healthz"), client.get("/api/runs"), client.get("/api/runs/nope"), client.get("/login")):
        assert answer.headers["content-security-policy"].startswith("default-src 'self'")
        assert answer.headers["x-content-type-options"] == "nosniff"


# -- the token and the login cookie -------------------------------------------------------------------


def test_without_a_token_nothing_asks_for_one(client):
    assert client.post("/api/events", content=body(started()), headers=ROBOT).status_code == 200
    assert client.get("/api/runs").status_code == 200


@pytest.mark.parametrize("path", ["/api/runs", "/api/runs/r1", "/api/runs/r1/events", "/api/runs/r1/stream",
                                  "/api/stream"])
def test_with_a_token_every_api_route_asks_for_it(make, path):
    client = make(token=TOKEN)
    answer = client.get(path)
    assert answer.status_code == 401 and answer.headers["www-authenticate"].startswith("Bearer")
    assert "token" in answer.json()["error"]


@pytest.mark.parametrize("header", ["Bearer wrong", "Bearer " + TOKEN[:-1], "Basic " + TOKEN, TOKEN, "Bearer",
                                    "Bearer " + TOKEN + "x", "Bearer \u00e9".encode("latin-1")])
def test_a_wrong_token_is_refused(make, header):
    client = make(token=TOKEN)
    answer = client.post("/api/events", content=body(started()), headers={**ROBOT, "Authorization": header})
    assert answer.status_code == 401
    assert client.get("/api/runs", headers={"Authorization": "Bearer " + TOKEN}).json() == []


def test_the_token_is_compared_in_constant_time(make, monkeypatch):
    import smdl.monitor.app as app_module

    seen = []
    real = app_module.hmac.compare_digest

    def spy(a, b):
        seen.append((a, b))
        return real(a, b)

    monkeypatch.setattr(app_module.hmac, "compare_digest", spy)
    client = make(token=TOKEN)
    client.get("/api/runs", headers={"Authorization": "Bearer guess"})
    assert (b"guess", TOKEN.encode()) in seen


def test_a_page_without_the_token_goes_to_the_login_form(make):
    client = make(token=TOKEN)
    answer = client.get("/runs/r1", follow_redirects=False)
    assert answer.status_code == 303 and answer.headers["location"] == "/login?next=/runs/r1"
    form = client.get("/login?next=/runs/r1")
    assert form.status_code == 200 and 'name="token"' in form.text and 'value="/runs/r1"' in form.text


def test_the_login_form_sets_an_httponly_strict_cookie_once_the_token_is_given(make):
    client = make(token=TOKEN)
    wrong = client.post("/login", data={"token": "nope", "next": "/"}, follow_redirects=False)
    assert wrong.status_code == 403 and "set-cookie" not in wrong.headers
    right = client.post("/login", data={"token": TOKEN, "next": "/runs/r1"}, follow_redirects=False)
    assert right.status_code == 303 and right.headers["location"] == "/runs/r1"
    cookie = right.headers["set-cookie"]
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie.replace("Strict", "strict")
    assert TOKEN not in cookie  # a keyed hash of it, not the token
    assert client.get("/api/runs").status_code == 200  # the client keeps the cookie


@pytest.mark.parametrize("target", ["//evil.example/", "http://evil.example/", "\\\\evil", "javascript:alert(1)", ""])
def test_after_login_only_a_path_of_this_monitor_is_followed(make, target):
    client = make(token=TOKEN)
    answer = client.post("/login", data={"token": TOKEN, "next": target}, follow_redirects=False)
    assert answer.headers["location"] == "/"


def test_the_login_form_shows_a_hostile_next_as_text(make):
    client = make(token=TOKEN)
    form = client.get('/login?next=/x"><script>alert(1)</script>')
    assert "<script>alert(1)</script>" not in form.text


def test_a_forged_cookie_is_refused(make):
    client = make(token=TOKEN)
    client.cookies.set("smdl_session", TOKEN)
    assert client.get("/api/runs").status_code == 401


def test_a_host_name_not_allowed_is_refused(make):
    client = make(allowed_hosts=("127.0.0.1", "localhost"))
    assert client.get("/healthz").status_code == 421  # TestClient says Host: testserver
    assert client.get("/healthz", headers={"Host": "localhost:8765"}).status_code == 200
    assert client.get("/healthz", headers={"Host": "127.0.0.1"}).status_code == 200
