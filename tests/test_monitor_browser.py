"""The monitor's pages in a real browser (issue 14): Debian's Chromium driven by Playwright,
against a real ``smdl monitor`` process on a free loopback port, fed over its HTTP API.

One smoke test runs by default (the lit node follows a live run joined late); the others are
marked slow. They skip, saying why, only when Playwright or Chromium cannot be had.
``SMDL_UPDATE_SCREENSHOTS=1`` also writes the three pages' screenshots into docs/images/
(they are always written into the test's artefacts folder).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import EXAMPLES, ROOT

sync_api = pytest.importorskip("playwright.sync_api", reason="the browser tests need Playwright (pip install playwright)")
pytest.importorskip("starlette", reason="smdl monitor needs the monitor extra (starlette, uvicorn)")

CHROMIUM = os.environ.get("SMDL_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
WAIT_MS = 60_000  # generous: the machine is small and shared; nothing here measures time
CHAIN = [{"source": "A", "target": "A", "name": "again"}, {"source": "A", "target": "B", "name": "next"},
         {"source": "B", "target": "C", "name": "next"}, {"source": "C", "target": "DONE", "name": "next"},
         {"source": "C", "target": "FAILED", "name": "lost"}]


class Monitor:
    """A running ``smdl monitor`` and a way to POST events to it."""

    def __init__(self, url: str) -> None:
        self.url = url

    def post(self, events: list[dict], robot: str, run_id: str) -> dict:
        body = "\n".join(json.dumps(event) for event in events).encode("utf-8")
        request = urllib.request.Request(self.url + "api/events", data=body,
                                         headers={"X-Smdl-Robot": robot, "X-Smdl-Run": run_id})
        with urllib.request.urlopen(request, timeout=60) as answer:
            told = json.load(answer)
        assert not told["rejected"], told
        return told


    def wait_for_run(self, robot: str, timeout: float = 120) -> dict:
        """The newest run of ``robot`` once the monitor has it (a real run takes its time to start)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with urllib.request.urlopen(self.url + "api/runs?robot=" + urllib.request.quote(robot), timeout=60) as answer:
                rows = json.load(answer)
            if rows:
                return rows[0]
            time.sleep(0.2)
        pytest.fail(f"no run of {robot} reached the monitor in {timeout} s")


class Run:
    """One run, its events written by hand (seq and stamps as a robot writes them)."""

    def __init__(self, monitor: Monitor, run_id: str, robot: str = "bot", sm_id: str = "chain",
                 transitions=CHAIN, initial: str = "A", machines=None, stamp: float | None = None) -> None:
        self.monitor, self.run_id, self.robot, self.sm_id = monitor, run_id, robot, sm_id
        self.seq = 0
        self.stamp = time.time() if stamp is None else stamp
        started = {"event": "started", "seq": 0, "stamp": self.stamp, "run_id": run_id, "sm_id": sm_id,
                   "initial": initial, "transitions": transitions}
        if machines is not None:
            started["machines"] = machines
        self.pending = [started]

    def add(self, event: str, seconds: float = 0.2, **fields) -> Run:
        self.seq += 1
        self.stamp += seconds
        self.pending.append({"event": event, "seq": self.seq, "stamp": self.stamp, **fields})
        return self

    def step(self, state: str, outcome: str | None, target: str | None, seconds: float = 0.2, **more) -> Run:
        return self.add("transition", seconds, state=state, outcome=outcome, target=target, duration_s=seconds, **more)

    def finish(self, result: str = "FINISHED", outcome: str | None = "DONE", state: str = "C") -> Run:
        return self.add("finished", 0.0, run_id=self.run_id, sm_id=self.sm_id, state=state, outcome=outcome,
                        result=result, duration_s=1.0, message="", userdata={})

    def send(self) -> Run:
        events, self.pending = self.pending, []
        self.monitor.post(events, self.robot, self.run_id)
        return self


def start_monitor(folder: Path, *extra: str):
    """A ``smdl monitor`` on a free loopback port: ``(process, url)``."""
    process = subprocess.Popen([sys.executable, "-m", "smdl", "monitor", "--store", str(folder / "runs.db"),
                                "--port", "0", *extra], stderr=subprocess.PIPE, text=True, cwd=folder)
    assert process.stderr is not None
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = process.stderr.readline()
        found = re.search(r"serving (http://\S+/)", line)
        if found:
            return process, found[1]
        if not line and process.poll() is not None:
            break
    process.kill()
    pytest.fail(f"smdl monitor did not start: {process.stderr.read()}")


def stop(process) -> None:
    process.terminate()
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@pytest.fixture(scope="module")
def specs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("specs")
    shutil.copy(EXAMPLES / "invalid" / "sm101_undefined_target.toml", folder / "broken.toml")
    shutil.copy(EXAMPLES / "demo" / "pick_and_place.toml", folder / "pick_and_place.toml")
    return folder


@pytest.fixture(scope="module")
def monitor(tmp_path_factory, specs):
    folder = tmp_path_factory.mktemp("monitor")
    # a body cap above the 10 MB hostile message (the default is 8 MiB)
    process, url = start_monitor(folder, "--spec-dir", str(specs), "--max-body", str(32 * 1024 * 1024))
    try:
        yield Monitor(url)
    finally:
        stop(process)


@pytest.fixture(scope="module")
def browser():
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"no Chromium at {CHROMIUM} (Debian: apt-get install chromium)")
    with sync_api.sync_playwright() as playwright:
        try:
            launched = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        except sync_api.Error as exc:
            pytest.skip(f"Chromium at {CHROMIUM} does not start under Playwright: {str(exc).splitlines()[0]}")
        try:
            yield launched
        finally:
            launched.close()


@pytest.fixture
def page(browser):
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    opened = context.new_page()
    opened.errors = []  # type: ignore[attr-defined]
    opened.on("pageerror", lambda error: opened.errors.append(str(error)))  # type: ignore[attr-defined]
    try:
        yield opened
    finally:
        context.close()


def wait_for(page, predicate: str, arg=None):
    """Wait until the JavaScript function ``predicate`` is true (a function, not a string to eval:
    the page's policy forbids eval, and the tests keep that policy on)."""
    page.wait_for_function(predicate, arg=arg, timeout=WAIT_MS)


def lit(page) -> list[str]:
    return page.eval_on_selector_all(".smdl-active.node", "nodes => nodes.map(n => n.id)")


def test_lit_node_follows_a_live_run_joined_late(monitor, page):
    run = Run(monitor, "live-1").step("A", "again", "A").step("A", "next", "B").send()
    page.goto(monitor.url + "runs/live-1")
    wait_for(page, "() => document.querySelector('#state-B.smdl-active') !== null")
    assert page.evaluate("() => document.body.dataset.state") == "B"
    assert lit(page) == ["state-B"]
    assert page.eval_on_selector_all("g.edge.smdl-taken", "edges => edges.length") == 2  # A again, A next
    assert page.locator("#steps tr").count() == 2  # the history before the page opened
    run.step("B", "next", "C").send()
    wait_for(page, "() => document.body.dataset.state === 'C'")
    wait_for(page, "() => document.querySelector('#state-C.smdl-active') !== null")
    assert lit(page) == ["state-C"]
    assert page.evaluate("() => document.body.dataset.result") is None
    run.step("C", "next", "DONE").finish().send()
    wait_for(page, "() => document.body.dataset.result === 'FINISHED'")
    assert page.evaluate("() => document.body.dataset.state") == ""
    assert lit(page) == []
    assert page.locator("#outcome").text_content() == "DONE"
    assert page.errors == []


def test_a_change_taken_before_the_fleet_stream_opened_is_shown(monitor, page):
    """The fleet stream has no replay: a step the monitor takes after the page read the runs and
    before its stream is subscribed must still reach the card (the page reads the runs again once
    the stream is open). The stream's request is held until that step is stored."""
    run = Run(monitor, "gap-1", robot="gap-bot").step("A", "next", "B").send()

    def hold(route):
        run.step("B", "next", "C").send()  # stored while the page has read the runs but has no stream
        route.continue_()

    page.route("**/api/stream", hold)
    page.goto(monitor.url + "?robot=gap-bot")
    wait_for(page, "() => (document.querySelector(\".card[data-robot='gap-bot']\") || {dataset: {}}).dataset.state === 'C'")
    assert page.errors == []


@pytest.mark.slow
def test_replay_steps_through_a_finished_run(monitor, page):
    Run(monitor, "replay-1").step("A", "again", "A").step("A", "next", "B").step("B", "next", "C") \
        .step("C", "next", "DONE").finish().send()
    page.goto(monitor.url + "runs/replay-1")
    wait_for(page, "() => document.body.dataset.result === 'FINISHED'")
    assert page.locator("#player").is_visible()
    page.click("#step-back")  # seq 4: C returned next, the run is about to finish
    wait_for(page, "() => document.body.dataset.position === '4'")
    assert page.evaluate("() => document.body.dataset.result") is None
    page.click("#step-back")  # seq 3: B returned next, C runs
    wait_for(page, "() => document.body.dataset.position === '3'")
    assert page.evaluate("() => document.body.dataset.state") == "C"
    assert lit(page) == ["state-C"]
    page.click("#step-back")
    page.click("#step-back")  # seq 1: A again, A runs
    wait_for(page, "() => document.body.dataset.position === '1'")
    assert lit(page) == ["state-A"]
    assert page.locator("#steps tr").count() == 1
    page.click("#step")
    wait_for(page, "() => document.body.dataset.state === 'B'")
    page.select_option("#speed", "4")
    page.click("#play")  # from here to the end, drawn by the same code as the live view
    wait_for(page, "() => document.body.dataset.result === 'FINISHED'")
    assert page.locator("#steps tr").count() == 4
    assert page.errors == []


HOSTILE_ROBOT = "<script>window.pwned=1</script>"
HOSTILE_MACHINE = '"><img src=x onerror="window.pwned=2">'
BIDI_STATE = "SAFE\u202egnp.exe"
MARKUP_STATE = "<b>bold</b><img src=x onerror=window.pwned=3>"


@pytest.mark.slow
def test_hostile_names_and_messages_stay_text(monitor, page):
    transitions = [{"source": BIDI_STATE, "target": MARKUP_STATE, "name": "<i>go</i>"},
                   {"source": MARKUP_STATE, "target": "DONE", "name": "next"}]
    huge = "<img src=x onerror=window.pwned=4>" + "x" * (10 * 1024 * 1024)
    run = Run(monitor, "hostile-1", robot=HOSTILE_ROBOT, sm_id=HOSTILE_MACHINE, transitions=transitions,
              initial=BIDI_STATE)
    run.add("warning", state=BIDI_STATE, message=huge)
    run.add("feedback", state=BIDI_STATE, type="<svg onload=window.pwned=5>", feedback={"text": "</pre><script>x</script>"})
    run.step(BIDI_STATE, "<i>go</i>", MARKUP_STATE)
    run.add("error", state=MARKUP_STATE, message="<script>window.pwned=6</script>",
            traceback="Traceback <img src=x onerror=window.pwned=7>")
    run.send()
    page.goto(monitor.url + "runs/hostile-1")
    wait_for(page, "state => document.body.dataset.state === state", MARKUP_STATE)
    assert page.locator("#robot").text_content() == HOSTILE_ROBOT
    assert page.locator("#machine").text_content() == HOSTILE_MACHINE
    wait_for(page, "() => document.querySelectorAll('.smdl-active.node').length === 1")  # found by its escaped id
    texts = page.locator("#messages").inner_text()
    assert "<script>window.pwned=6</script>" in texts and "Traceback" in page.locator("#messages").text_content()
    warning = page.locator(".message.warning .text").text_content()
    assert warning.startswith("<img src=x onerror=window.pwned=4>") and "more characters" in warning
    assert len(warning) < 10_000  # a 10 MB message is cut
    steps = page.locator("#steps").inner_text()
    assert "SAFE<U+202E>gnp.exe" in steps and "\u202e" not in steps  # a bidi control is shown, not obeyed
    for address in ("", "machines/" + urllib.request.quote(HOSTILE_MACHINE, safe="")):
        page.goto(monitor.url + address)
        if address:
            wait_for(page, "() => document.body.dataset.ready === 'true'")
        else:
            wait_for(page, "robot => [...document.querySelectorAll('.card .robot')].some(n => n.textContent === robot)",
                     HOSTILE_ROBOT)
    assert page.evaluate("() => window.pwned") is None
    assert page.evaluate("() => document.querySelectorAll('img, script:not([src])').length") == 0
    assert page.errors == []


@pytest.mark.slow
def test_a_run_of_an_invalid_spec_shows_its_diagnostics(monitor, page):
    transitions = [{"source": "UNDOCK", "target": "GO_HOME", "name": "done"}]
    Run(monitor, "invalid-1", sm_id="undefined_target", transitions=transitions, initial="UNDOCK").send()
    page.goto(monitor.url + "runs/invalid-1")
    wait_for(page, "() => document.querySelectorAll('#diagnostics li').length > 0")
    assert page.locator("#problems").is_visible()
    told = page.locator("#diagnostics").inner_text()
    assert "broken.toml:16:24" in told and "SM101" in told and "GO_HOME" in told
    assert "has errors" in page.locator("#problem-text").text_content()
    assert page.evaluate("() => document.body.dataset.state") == "UNDOCK"  # the run is still shown
    assert page.errors == []


@pytest.mark.slow
def test_nested_machine_is_collapsed_until_opened(monitor, page):
    root = [{"source": "PICK", "target": "PLACE", "name": "PICKED"}, {"source": "PLACE", "target": "DONE", "name": "ok"}]
    inner = [{"source": "GRASP", "target": "LIFT", "name": "ok"}, {"source": "LIFT", "target": "PICKED", "name": "ok"}]
    run = Run(monitor, "nested-1", sm_id="nested_chain", transitions=root, initial="PICK",
              machines={"": root, "PICK": inner})
    run.add("state_entered", state="PICK", path=["PICK"], machine="nested_chain", kind="machine")
    run.step("GRASP", "ok", "LIFT", path=["PICK", "GRASP"], machine="PICK").send()
    page.goto(monitor.url + "runs/nested-1")
    wait_for(page, "() => document.body.dataset.state === 'PICK/LIFT'")
    wait_for(page, "() => document.querySelector('#state-PICK.smdl-active.smdl-composite') !== null")
    assert page.locator("#state-PICK\\.LIFT").count() == 0  # collapsed: its inside is not drawn
    page.click("#state-PICK")
    wait_for(page, "() => document.querySelector('[id=\"state-PICK.LIFT\"].smdl-active') !== null")
    assert page.locator("#crumbs .crumb").all_text_contents() == ["nested_chain", "PICK"]
    page.click("#crumbs .crumb >> nth=0")  # back out
    wait_for(page, "() => document.querySelector('#state-PICK.smdl-active') !== null")
    assert page.locator("#crumbs .crumb").count() == 1
    assert page.errors == []


@pytest.mark.slow
def test_statistics_page_dashes_transitions_never_taken(monitor, page):
    Run(monitor, "stats-1", sm_id="stats_chain").step("A", "next", "B", 1.0).step("B", "next", "C", 2.0) \
        .step("C", "next", "DONE", 3.0).finish().send()
    Run(monitor, "stats-2", sm_id="stats_chain").step("A", "again", "A", 0.5).step("A", "next", "B", 1.5) \
        .step("B", "next", "C", 2.5).step("C", "lost", "FAILED", 1.0).finish("FAILED", "FAILED").send()
    page.goto(monitor.url + "machines/stats_chain")
    wait_for(page, "() => document.body.dataset.ready === 'true'")
    rows = page.locator("#states tr")
    assert rows.count() == 3
    assert page.locator("#states tr[data-state='A'] td.num").first.text_content() == "3"
    assert page.locator("#states .boxplot").count() == 3
    assert page.eval_on_selector_all("g.edge.smdl-never", "edges => edges.length") == 0
    assert page.eval_on_selector_all("g.edge.smdl-taken", "edges => edges.length") == 5
    Run(monitor, "stats-3", sm_id="stats_two", transitions=CHAIN).step("A", "next", "B").send()
    page.goto(monitor.url + "machines/stats_two")
    wait_for(page, "() => document.body.dataset.ready === 'true'")
    assert page.eval_on_selector_all("g.edge.smdl-never", "edges => edges.length") == 4
    assert page.locator("#transitions tr.never").count() == 4
    assert page.errors == []


@pytest.mark.slow
def test_a_long_runs_card_reads_only_its_recent_events(monitor, page):
    run = Run(monitor, "long-1", robot="long-robot", sm_id="long_chain")
    for _ in range(2100):
        run.step("A", "again", "A", 0.01)
    run.step("A", "next", "B").send()
    asked: list[str] = []
    page.on("request", lambda request: asked.append(request.url))
    page.goto(monitor.url + "?robot=long-robot")
    wait_for(page, "() => (document.querySelector(\".card[data-robot='long-robot']\") || {dataset: {}}).dataset.state === 'B'")
    reads = [url for url in asked if "/api/runs/long-1/events" in url]
    # the started event, then the recent past from seq 1901 on; once the stream is open the page
    # reads the runs again, and the card then asks only for what came after what it has
    assert reads and "after=1901" in reads[1], reads
    after = [int(re.search(r"after=(-?\d+)", url)[1]) for url in reads]
    assert all(url.endswith("after=-1&limit=1") or seq >= 1901 for url, seq in zip(reads, after, strict=True)), reads
    assert page.locator(".card[data-robot='long-robot'] .strip .block").count() == 24
    assert page.errors == []


GATED = """sm_id = "gated"
states = ["A", "B", "C"]
outcomes = ["DONE"]
success_outcomes = ["DONE"]
[state_descriptions.A]
state_module_name = "page_support.states"
state_class_name = "Gate"
initial_state = true
transitions = { next = "B" }
[state_descriptions.B]
state_module_name = "page_support.states"
state_class_name = "Gate"
transitions = { next = "C" }
[state_descriptions.C]
state_module_name = "page_support.states"
state_class_name = "Gate"
transitions = { next = "DONE" }
"""


@pytest.mark.slow
def test_real_runs_sending_to_the_monitor_are_followed_live(monitor, page, tmp_path):
    """Real `smdl run --monitor` processes whose states end when the test opens their gates."""
    spec = tmp_path / "gated.toml"
    spec.write_text(GATED)
    gates = {robot: tmp_path / f"gates-{robot}" for robot in ("arm-1", "arm-2")}
    runs = {}
    try:
        for robot, folder in gates.items():
            folder.mkdir()
            runs[robot] = subprocess.Popen(
                [sys.executable, "-m", "smdl", "run", str(spec), "--monitor", monitor.url, "--robot", robot,
                 "--path", str(Path(__file__).parent), "-q"],
                env={**os.environ, "SMDL_GATES": str(folder)}, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        for robot in runs:
            monitor.wait_for_run(robot)
        (gates["arm-1"] / "A").touch()  # arm-1 goes on to B before the page opens; arm-2 stays in A
        page.goto(monitor.url + "?sm_id=gated")
        wait_for(page, "() => ['arm-1', 'arm-2'].every(r => (document.querySelector(`.card[data-robot='${r}']`) || {dataset: {}}).dataset.state)")
        wait_for(page, "() => document.querySelector(\".card[data-robot='arm-1']\").dataset.state === 'B'")
        assert page.locator(".card[data-robot='arm-2']").get_attribute("data-state") == "A"
        run_id = page.locator(".card[data-robot='arm-1']").get_attribute("data-run-id")
        page.goto(monitor.url + "runs/" + run_id)  # joined late: A is history, B runs
        wait_for(page, "() => document.querySelector('#state-B.smdl-active') !== null")
        assert page.locator("#steps tr").count() == 1
        (gates["arm-1"] / "B").touch()
        wait_for(page, "() => document.querySelector('#state-C.smdl-active') !== null")
        assert page.evaluate("() => document.body.dataset.state") == "C"
        (gates["arm-1"] / "C").touch()
        wait_for(page, "() => document.body.dataset.result === 'FINISHED'")
        assert runs["arm-1"].wait(timeout=180) == 0
        for name in "ABC":
            (gates["arm-2"] / name).touch()
        assert runs["arm-2"].wait(timeout=180) == 0
        page.goto(monitor.url + "?robot=arm-2")
        wait_for(page, "() => document.querySelector(\".card[data-robot='arm-2'] .result\").textContent === 'FINISHED'")
        assert page.locator(".card:visible").count() == 1  # the robot filter
        assert page.errors == []
    finally:
        for process in runs.values():
            if process.poll() is None:
                process.kill()
            process.communicate()


def demo_events(tmp_path: Path, spec: Path) -> list[dict]:
    """A real run of the demo pick-and-place machine (its simulated states), as events."""
    out = tmp_path / "demo.jsonl"
    done = subprocess.run([sys.executable, "-m", "smdl", "run", str(spec), "--events", str(out), "-q"],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return [json.loads(line) for line in out.read_text().splitlines()]


def replayed(events: list[dict], run_id: str, start: float, upto: int | None = None) -> list[dict]:
    """``events`` as another run: its own run_id, stamps from ``start`` a few seconds per step."""
    answer = []
    for event in events[:upto]:
        event = {**event, "stamp": start + 3.5 * event["seq"] + (event["seq"] % 3) * 1.7}
        if "run_id" in event:
            event["run_id"] = run_id
        if event["event"] == "transition":
            event["duration_s"] = 3.5 + (event["seq"] % 3) * 1.7
        answer.append(event)
    return answer


@pytest.mark.slow
def test_screenshots_of_the_three_pages(monitor, page, specs, tmp_path, tmp_path_factory):
    events = demo_events(tmp_path, EXAMPLES / "demo" / "pick_and_place.toml")
    now = time.time()
    fleet = [("lab-arm-1", "demo-1", None, now - 40), ("lab-arm-2", "demo-2", 5, now - 25),
             ("mobile-base", "demo-3", None, now - 300), ("lab-arm-3", "demo-4", 3, now - 60)]
    for robot, run_id, upto, start in fleet:
        monitor.post(replayed(events, run_id, start, upto), robot, run_id)
    Run(monitor, "chain-ok", robot="sim-robot", sm_id="chain").step("A", "next", "B").step("B", "next", "C") \
        .step("C", "next", "DONE").finish().send()
    shots = tmp_path_factory.getbasetemp() / "screenshots"
    shots.mkdir(exist_ok=True)
    update = os.environ.get("SMDL_UPDATE_SCREENSHOTS") == "1"

    def shoot(name: str) -> None:
        page.screenshot(path=str(shots / name))
        if update:
            shutil.copy(shots / name, ROOT / "docs" / "images" / name)

    page.goto(monitor.url)
    wait_for(page, "() => document.querySelectorAll('.card .strip .block').length >= 10")
    shoot("monitor-fleet.png")
    page.goto(monitor.url + "runs/demo-2")
    wait_for(page, "() => document.querySelector('.smdl-active.node') !== null")
    page.uncheck("#follow")
    page.click("#fit")
    shoot("monitor-run.png")
    page.goto(monitor.url + "machines/simple_pick_and_place")
    wait_for(page, "() => document.body.dataset.ready === 'true'")
    shoot("monitor-stats.png")
    for name in ("monitor-fleet.png", "monitor-run.png", "monitor-stats.png"):
        assert (shots / name).stat().st_size > 10_000
    assert page.errors == []
