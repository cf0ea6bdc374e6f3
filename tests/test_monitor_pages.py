"""The monitor's pages and their two drawing routes (issue 14): the diagram of a run and the
statistics of a machine, through the application (starlette's test client), no browser.

What a browser shows is tested in tests/test_monitor_browser.py.
"""

from __future__ import annotations

import json
import re
import shutil

import pytest
from conftest import EXAMPLES, ROOT
from test_monitor_stats import STRUCTURE, run_lines

pytest.importorskip("starlette")
pytest.importorskip("httpx")

from starlette.testclient import TestClient  # noqa: E402

from smdl.monitor.app import create_app  # noqa: E402
from smdl.monitor.options import MonitorOptions  # noqa: E402
from smdl.store import open_store  # noqa: E402
from smdl.store.stats import machine_stats  # noqa: E402
from smdl.validate import Session, Source  # noqa: E402

STATIC = ROOT / "smdl" / "monitor" / "static"
needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="the diagram needs Graphviz's `dot`")


@pytest.fixture
def specs(tmp_path):
    folder = tmp_path / "specs"
    folder.mkdir()
    shutil.copy(EXAMPLES / "invalid" / "sm101_undefined_target.toml", folder / "broken.toml")
    shutil.copy(EXAMPLES / "composition" / "inline_nested.toml", folder / "nested.toml")
    return folder


@pytest.fixture
def client(tmp_path, specs):
    store = open_store(str(tmp_path / "runs.db"))
    with TestClient(create_app(store, MonitorOptions(spec_dirs=(str(specs),)))) as answer:
        answer.store = store  # type: ignore[attr-defined]
        yield answer
    store.close()


def post(client, lines, robot="bot"):
    answer = client.post("/api/events", content="\n".join(lines), headers={"X-Smdl-Robot": robot})
    assert answer.status_code == 200, answer.text
    assert not answer.json()["rejected"], answer.json()
    return answer.json()


@pytest.mark.parametrize("path, page", [("/", "fleet"), ("/runs/some-run", "run"), ("/machines/m", "machine")])
def test_pages_are_static_files_under_a_strict_policy(client, path, page):
    answer = client.get(path)
    assert answer.status_code == 200
    assert answer.headers["content-type"].startswith("text/html")
    policy = answer.headers["content-security-policy"]
    assert "default-src 'self'" in policy and "script-src 'self'" in policy and "unsafe" not in policy
    assert f'data-page="{page}"' in answer.text


@pytest.mark.parametrize("name", sorted(p.name for p in STATIC.iterdir()))
def test_static_files_load_nothing_from_elsewhere_and_run_no_inline_code(client, name):
    text = (STATIC / name).read_text()
    assert client.get(f"/static/{name}").status_code == 200
    assert not re.search(r"(src|href)=\"(https?:)?//", text), "no CDN: every file is the package's"
    assert "<style" not in text and " style=" not in text and " on" + "click=" not in text
    for script in re.findall(r"<script[^>]*>", text):
        assert 'src="/static/' in script  # no inline script: the policy would refuse it anyway


def test_the_script_writes_text_only():
    code = (STATIC / "monitor.js").read_text()
    for sink in (".innerHTML", ".outerHTML", "insertAdjacentHTML", "document.write", "eval(", "new Function"):
        assert sink not in code, sink


@needs_dot
def test_diagram_from_the_started_events_structure(client):
    post(client, run_lines("r1", [("A", "again", "A", 1.0)]))
    answer = client.get("/api/runs/r1/diagram.svg")
    assert answer.status_code == 200, answer.text
    assert answer.headers["content-type"].startswith("image/svg+xml")
    assert answer.headers["x-smdl-drawn-from"] == "events"
    svg = answer.text
    assert svg.startswith("<svg")
    assert "<title>" not in svg and "<!--" not in svg  # Graphviz's DOT ids, which the page would parse for nothing
    for node in ("state&#45;A", "state&#45;B", "outcome&#45;DONE", "outcome&#45;FAILED"):
        assert f'id="{node}"' in svg
    keys = sorted(json.loads(k.replace("&quot;", '"')) for k in re.findall(r'data-keys="([^"]*)"', svg))
    assert keys == sorted([[], [["A", "again"]], [["A", "next"]], [["B", "next"]], [["B", "lost"]]])


@needs_dot
def test_diagram_from_the_spec_with_the_runs_digest_opens_nested_machines(client, specs):
    checked = Session().validate(Source(str(specs / "nested.toml")))
    sm_id = checked.spec.sm_id
    started = {"event": "started", "seq": 0, "stamp": 1.0, "run_id": "n1", "sm_id": sm_id, "initial": "X",
               "transitions": []}
    post(client, [json.dumps(started)])
    closed = client.get("/api/runs/n1/diagram.svg")
    assert closed.headers["x-smdl-drawn-from"] == "spec"  # same sm_id, no digest stored: the spec of that machine
    composite = next(state for state in checked.spec.descriptions.values() if state.kind == "machine")
    inner = next(iter(composite.machine.descriptions))
    assert f'id="state&#45;{composite.name}"' in closed.text and 'class="cluster"' not in closed.text
    opened = client.get(f"/api/runs/n1/diagram.svg?open={composite.name}")
    assert f'id="state&#45;{composite.name}" class="cluster"' in opened.text
    assert f'id="state&#45;{composite.name}.{inner}"' in opened.text


def test_a_run_of_an_invalid_spec_answers_its_diagnostics(client):
    started = {"event": "started", "seq": 0, "stamp": 1.0, "run_id": "bad", "sm_id": "undefined_target",
               "initial": "UNDOCK", "transitions": [{"source": "UNDOCK", "target": "GO_HOME", "name": "done"}]}
    post(client, [json.dumps(started)])
    answer = client.get("/api/runs/bad/diagram.svg")
    assert answer.status_code == 422
    told = answer.json()
    assert "has errors" in told["error"]
    assert [(d["code"], d["file"], d["line"]) for d in told["diagnostics"]] == [("SM101", "broken.toml", 16)]


def test_a_run_with_nothing_to_draw_says_so(client):
    started = {"event": "started", "seq": 0, "stamp": 1.0, "run_id": "empty", "sm_id": "nothing",
               "initial": "A", "transitions": []}
    post(client, [json.dumps(started)])
    answer = client.get("/api/runs/empty/diagram.svg")
    assert answer.status_code == 422
    assert "no transitions to draw" in answer.json()["error"]
    assert client.get("/api/runs/unknown/diagram.svg").status_code == 404


def test_stats_are_the_stores_figures(client):
    post(client, run_lines("r1", [("A", "again", "A", 1.0), ("A", "next", "B", 2.0), ("B", "next", "DONE", 1.0)]))
    post(client, run_lines("r2", [("A", "next", "B", 4.0), ("B", "lost", "FAILED", 1.0)], result="FAILED"))
    answer = client.get("/api/machines/m/stats")
    assert answer.status_code == 200
    told = answer.json()
    assert told["run_id"] in ("r1", "r2")
    assert {key: told[key] for key in ("runs", "states", "transitions", "results")} == \
        {key: value for key, value in machine_stats(client.store, "m").as_json().items() if key != "sm_id"}
    assert {(t["source"], t["name"]): t["taken"] for t in told["transitions"]} == {
        ("A", "again"): 1, ("A", "next"): 2, ("B", "next"): 1, ("B", "lost"): 1}
    assert client.get("/api/machines/none/stats").status_code == 404
    assert len(STRUCTURE) == len(told["transitions"])


@needs_dot
def test_drawings_are_kept_per_machine_and_drawn_again_when_the_spec_changes(tmp_path):
    from smdl.monitor.diagram import Drawings, SpecIndex, draw_run
    from smdl.store.base import RunRow

    folder = tmp_path / "specs"
    folder.mkdir()
    spec = folder / "pick.toml"
    spec.write_text((EXAMPLES / "demo" / "pick_and_place.toml").read_text())
    index, cache = SpecIndex([str(folder)]), Drawings(size=2)

    def row(run_id):
        return RunRow(run_id, "bot", "simple_pick_and_place", None, None, 1.0, None, None, None, None, None, 0, "{}")

    first = draw_run(row("r1"), index, (), cache)
    assert first.source == "spec" and draw_run(row("r2"), index, (), cache) is first  # another run, same machine
    spec.write_text(spec.read_text().replace('failed_after_retrying = "FAILED"', 'gave_up = "FAILED"', 1))
    again = draw_run(row("r3"), index, (), cache)
    assert again is not first and again.svg != first.svg
    events = RunRow("r4", "bot", "other", None, None, 1.0, None, None, None, None, None, 0,
                    json.dumps({"initial": "A", "transitions": STRUCTURE}))
    assert draw_run(events, index, (), cache).source == "events"
    assert len(cache.kept) == 2  # the oldest dropped


@needs_dot
def test_a_diagram_loaded_again_is_answered_not_modified(client):
    post(client, run_lines("r1", [("A", "again", "A", 1.0)]))
    first = client.get("/api/runs/r1/diagram.svg")
    tag = first.headers["etag"]
    assert first.status_code == 200 and tag.startswith('"') and tag.endswith('"')
    again = client.get("/api/runs/r1/diagram.svg", headers={"If-None-Match": tag})
    assert again.status_code == 304 and again.content == b"" and again.headers["etag"] == tag
    assert client.get("/api/runs/r1/diagram.svg", headers={"If-None-Match": '"other"'}).text == first.text
    opened = client.get("/api/runs/r1/diagram.svg?open=A")  # another drawing, another tag
    assert opened.status_code == 200


@pytest.mark.parametrize("run_id, quoted", [("r1", "r1"), ("a b/c?d", "a%20b%2Fc%3Fd"), ("x!*'()~é", "x!*'()~%C3%A9")])
def test_the_run_page_tells_the_browser_to_fetch_its_diagram_at_once(client, run_id, quoted):
    # the URL monitor.js asks for: "/api/runs/" + encodeURIComponent(runId) + "/diagram.svg"
    answer = client.get("/runs/" + quoted)
    assert answer.status_code == 200
    assert answer.headers["link"] == f"</api/runs/{quoted}/diagram.svg>; rel=preload; as=fetch; crossorigin=anonymous"
    assert "link" not in client.get("/").headers


@needs_dot
def test_the_spec_dir_machines_are_drawn_at_start_before_any_page(tmp_path, specs):
    from smdl.monitor.pages import drawings

    store = open_store(str(tmp_path / "runs.db"))
    with TestClient(create_app(store, MonitorOptions(spec_dirs=(str(specs),)))) as client:
        client.app.state.warming.join(timeout=120)
        kept = drawings(client.app).kept
        assert [key[1] for key in kept] == [str(specs / "nested.toml")]  # the broken spec is not drawn
        drawing = next(iter(kept.values()))
        checked = Session().validate(Source(str(specs / "nested.toml")))
        post(client, [json.dumps({"event": "started", "seq": 0, "stamp": 1.0, "run_id": "w1",
                                  "sm_id": checked.spec.sm_id, "initial": "X", "transitions": []})])
        answer = client.get("/api/runs/w1/diagram.svg")
        assert answer.text == drawing.svg and answer.headers["etag"] == drawing.etag  # the one drawn at start
    store.close()


def test_a_drawing_asked_for_at_once_by_many_is_drawn_once(monkeypatch):
    import threading

    from smdl.monitor import diagram as d
    from smdl.store.base import RunRow

    calls = []
    release = threading.Event()

    def slow(row, known, opened):
        calls.append(row.run_id)
        release.wait(10)
        return d.Drawing("<svg/>", "events")

    monkeypatch.setattr(d, "_draw", slow)
    cache = d.Drawings()
    rows = [RunRow(f"r{n}", "bot", "m", None, None, 1.0, None, None, None, None, None, 0, "{}") for n in range(4)]
    answers: list = []
    threads = [threading.Thread(target=lambda row=row: answers.append(d.draw_run(row, None, (), cache))) for row in rows]
    for thread in threads:
        thread.start()
    while not calls:
        threading.Event().wait(0.01)
    threading.Event().wait(0.3)  # the others asking meanwhile (were they late, they would find it kept: a pass too)
    release.set()
    for thread in threads:
        thread.join(10)
    assert len(calls) == 1 and len(answers) == 4 and len({id(answer) for answer in answers}) == 1
    assert answers[0].etag and not cache.drawing  # no lock left behind
