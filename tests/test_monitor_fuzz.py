"""POST /api/events under random bodies (issue 14): never a 500, and a bad line never drops the good ones."""

from __future__ import annotations

import itertools
import json
import string
import warnings

import pytest
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("starlette")
pytest.importorskip("httpx")

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    from starlette.testclient import TestClient

from smdl.monitor.app import create_app  # noqa: E402
from smdl.monitor.options import MonitorOptions  # noqa: E402
from smdl.store import open_store  # noqa: E402

RUNS = itertools.count()


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    store = open_store(str(tmp_path_factory.mktemp("fuzz") / "runs.db"))
    with TestClient(create_app(store, MonitorOptions(max_body=64 * 1024))) as test_client:
        yield test_client
    store.close()


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12,
)
# junk: a line that is no event (random bytes without a line break, or JSON that is not an event)
junk_line = st.one_of(
    st.binary(max_size=200).map(lambda b: b.replace(b"\n", b" ").replace(b"\r", b" ")),
    json_values.filter(lambda v: not (isinstance(v, dict) and "seq" in v)).map(
        lambda v: json.dumps(v).encode()),
    st.sampled_from([b'{"event": "transition", "seq": -1, "stamp": 1}', b'{"event": "", "seq": 1, "stamp": 1}',
                     b'{"event": "x", "seq": 1, "stamp": "now"}', b'{"event": "x", "seq": 1.5, "stamp": 1}',
                     b'{"event": "started", "seq": 0, "stamp": 1, "run_id": "z"}', b"[]", b"null", b"\xff\xfe",
                     b'{"event": "x", "seq": 1, "stamp": 1e999}', b"[" * 5000]),
)


def good_lines(run_id: str, count: int) -> list[bytes]:
    lines = [json.dumps({"event": "started", "seq": 0, "stamp": 1.0, "run_id": run_id, "sm_id": "M",
                         "initial": "A", "transitions": []}).encode()]
    lines += [json.dumps({"event": "transition", "seq": seq, "stamp": 1.0 + seq, "state": "A", "outcome": "ok",
                          "target": "A", "duration_s": 0.0}).encode() for seq in range(1, count)]
    return lines


@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(good=st.integers(1, 8), junk=st.lists(junk_line, max_size=8), data=st.data())
def test_junk_lines_never_drop_the_good_ones(client, good, junk, data):
    run_id = f"fuzz{next(RUNS)}"
    lines = good_lines(run_id, good)
    places = sorted(data.draw(st.lists(st.integers(1, len(lines)), min_size=len(junk), max_size=len(junk))))
    mixed = list(lines)
    for offset, (place, line) in enumerate(zip(places, junk, strict=True)):
        mixed.insert(place + offset, line)  # never before the started line
    answer = client.post("/api/events", content=b"\n".join(mixed), headers={"X-Smdl-Robot": "fuzz"})
    assert answer.status_code == 200
    report = answer.json()
    assert report["stored"] == good
    numbers = {number for number, line in enumerate(mixed, 1) if line in junk and line.strip()}
    assert {r["line"] for r in report["rejected"]} == numbers
    stored = client.get(f"/api/runs/{run_id}/events").json()
    assert [e["seq"] for e in stored] == list(range(good))
    again = client.post("/api/events", content=b"\n".join(mixed), headers={"X-Smdl-Robot": "fuzz"}).json()
    assert again["stored"] == 0 and again["duplicates"] == good  # a retry stores nothing twice


@settings(max_examples=examples(100), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(raw=st.binary(max_size=3000),
       robot=st.text(alphabet=string.printable, max_size=200),
       run=st.none() | st.text(alphabet=string.ascii_letters, max_size=300))
def test_any_body_and_headers_get_an_answer_never_a_500(client, raw, robot, run):
    headers = {"X-Smdl-Robot": robot, **({"X-Smdl-Run": run} if run is not None else {})}
    answer = client.post("/api/events", content=raw, headers=headers)
    assert answer.status_code in (200, 400, 413)
    assert isinstance(answer.json(), dict)
    if answer.status_code != 200:
        assert answer.json()["error"]
