"""The monitor's run page in a real browser (Chromium, Playwright) against a real ``smdl monitor``.

1. **Load to first lit state** of a 300-state machine (goal: <= 2 s), the diagram drawn from its
   spec in ``--spec-dir``: the time from ``page.goto`` until a node has ``smdl-active``: the
   machine's first page since the monitor started, a page in a new browser (nothing cached in
   it), the same page loaded again; the same for a 3-state machine, measured in the same rounds,
   as the floor the ratio is taken over.
2. **POST to DOM**: ``--robots`` robots each POST one step every ``1/--rate`` s for
   ``--seconds`` s while a page follows one of them; the delay from the POST of each of its
   steps to the page's ``body.dataset.state`` showing it (p50, p99; goal p99 <= 250 ms), and
   how many of its steps the page never showed.

Each robot POSTs over one kept-alive connection, as ``smdl run --monitor`` does
(``--new-connections``: a new one per POST); the figure says which steps/s the robots reached.

Usage: python benchmarks/bench_monitor_page.py [--states 300] [--repeat 3] [--robots 20]
[--rate 10] [--seconds 15] [--new-connections] [--no-load]
"""

from __future__ import annotations

import argparse
import http.client
import json
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import urllib.parse
import urllib.request
from pathlib import Path

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


def chain_spec(sm_id: str, count: int) -> str:
    """A machine of ``count`` states in a chain, each with a retry and a failure (a ROPOD-shaped task)."""
    names = [f"S{number:03d}" for number in range(count)]
    lines = [f'sm_id = "{sm_id}"', "states = [" + ", ".join(f'"{n}"' for n in names) + "]",
             'outcomes = ["DONE", "FAILED"]', ""]
    for number, name in enumerate(names):
        after = names[number + 1] if number + 1 < count else "DONE"
        lines += [f"[state_descriptions.{name}]", 'state_module_name = "bench_states"', 'state_class_name = "Step"']
        if number == 0:
            lines.append("initial_state = true")
        lines += [f"[state_descriptions.{name}.transitions]", f'next = "{after}"', f'retry = "{name}"',
                  'failed = "FAILED"', ""]
    return "\n".join(lines)


def structure(count: int) -> list[dict]:
    names = [f"S{number:03d}" for number in range(count)]
    edges = []
    for number, name in enumerate(names):
        after = names[number + 1] if number + 1 < count else "DONE"
        edges += [{"source": name, "target": after, "name": "next"}, {"source": name, "target": name, "name": "retry"},
                  {"source": name, "target": "FAILED", "name": "failed"}]
    return edges


def post(url: str, events: list[dict], robot: str, run_id: str, connection=None) -> None:
    """POST ``events`` as JSON lines; over ``connection`` (kept alive, as ``smdl run --monitor`` does) when given."""
    body = "\n".join(json.dumps(event) for event in events).encode()
    headers = {"X-Smdl-Robot": robot, "X-Smdl-Run": run_id}
    if connection is not None:
        connection.request("POST", "/api/events", body=body, headers={**headers, "Content-Type": "application/x-ndjson"})
        answer = connection.getresponse()
        answer.read()
        if answer.status != 200:
            raise SystemExit(f"POST answered {answer.status}")
        return
    request = urllib.request.Request(url + "api/events", data=body, headers=headers)
    with urllib.request.urlopen(request, timeout=60) as answer:
        answer.read()


def started(run_id: str, sm_id: str, count: int) -> dict:
    return {"event": "started", "seq": 0, "stamp": time.time(), "run_id": run_id, "sm_id": sm_id, "initial": "S000",
            "transitions": structure(count)}


def step(seq: int, state: str, target: str) -> dict:
    return {"event": "transition", "seq": seq, "stamp": time.time(), "state": state, "outcome": "next",
            "target": target, "duration_s": 0.1}


def start_monitor(folder: Path):
    process = subprocess.Popen([sys.executable, "-m", "smdl", "monitor", "--store", str(folder / "runs.db"), "--port",
                                "0", "--spec-dir", str(folder / "specs")], stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    while True:
        line = process.stderr.readline()
        found = re.search(r"serving (http://\S+/)", line)
        if found:
            return process, found[1]
        if not line:
            raise SystemExit("smdl monitor did not start")


def load_time(page, url: str) -> float:
    began = time.perf_counter()
    page.goto(url)
    page.wait_for_selector(".smdl-active.node", timeout=120_000)
    return time.perf_counter() - began


def first_lit(browser, url: str, sizes: dict, repeat: int) -> None:
    runs = {}
    for sm_id, count in sizes.items():
        for round_ in range(repeat):
            run_id = f"{sm_id}-{round_}"
            post(url, [started(run_id, sm_id, count), step(1, "S000", "S001")], "bench", run_id)
            runs.setdefault(sm_id, []).append(run_id)
    figures: dict = {sm_id: {"first": [], "again": []} for sm_id in sizes}
    for round_ in range(repeat):
        for sm_id in sizes:  # in turns, so the machine's load drifts on both alike
            context = browser.new_context(viewport={"width": 1280, "height": 800})
            page = context.new_page()
            address = url + "runs/" + runs[sm_id][round_]
            figures[sm_id]["first"].append(load_time(page, address))
            figures[sm_id]["again"].append(load_time(page, address))
            context.close()
    small, big = list(sizes)
    # the first round's first load is the machine's first page since the monitor started; the
    # rounds after it open a new browser context (nothing cached in the browser) onto the same monitor
    kinds = {"first page since start": lambda kind: kind["first"][0],
             "a new browser": lambda kind: min(kind["first"][1:] or kind["first"]),
             "loaded again": lambda kind: min(kind["again"])}
    for name, pick in kinds.items():
        floor, value = pick(figures[small]), pick(figures[big])
        print(f"load to first lit state, {name:22}: {sizes[big]} states {value:.3f} s, {sizes[small]} states "
              f"{floor:.3f} s (ratio {value / floor:.2f}x; goal <= 2 s)")


def cpu_seconds(pid: int) -> float:
    """User and system CPU time of process ``pid`` so far (Linux; 0 elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def post_to_dom(browser, url: str, robots: int, rate: float, seconds: float, new_connections: bool = False,
                monitor_pid: int = 0) -> None:
    count = int(rate * seconds) + 2
    for number in range(robots):
        run_id = f"load-{number}"
        post(url, [started(run_id, "load", count)], f"robot-{number}", run_id)
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    page = context.new_page()
    # recorded by the harness (an init script, outside the page's policy): when dataset.state changed, to what
    page.add_init_script("""
      window.__seen = [];
      new MutationObserver(() => window.__seen.push([Date.now(), document.body.dataset.state]))
        .observe(document, {subtree: true, attributes: true, attributeFilter: ["data-state"]});
    """)
    page.goto(url + "runs/load-0")
    page.wait_for_selector(".smdl-active.node", timeout=120_000)
    posted: dict = {}
    sent: dict = {}
    stop = time.monotonic() + seconds

    def robot(number: int) -> None:
        seq = 1
        address = urllib.parse.urlsplit(url)
        connection = None if new_connections else http.client.HTTPConnection(address.hostname, address.port, timeout=60)
        while time.monotonic() < stop and seq < count - 1:
            state, target = f"S{seq - 1:03d}", f"S{seq:03d}"
            now = time.time()
            post(url, [step(seq, state, target)], f"robot-{number}", f"load-{number}", connection)
            if number == 0:
                posted[target] = now
            seq += 1
            time.sleep(max(0.0, 1 / rate - (time.time() - now)))
        if connection is not None:
            connection.close()
        sent[number] = seq - 1

    threads = [threading.Thread(target=robot, args=(number,)) for number in range(robots)]
    cpu_before, own_before, wall_before = cpu_seconds(monitor_pid), cpu_seconds(os.getpid()), time.monotonic()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    cpu, own = cpu_seconds(monitor_pid) - cpu_before, cpu_seconds(os.getpid()) - own_before
    wall = time.monotonic() - wall_before
    time.sleep(2)
    seen: dict = {}
    for stamp, state in page.evaluate("() => window.__seen"):
        seen.setdefault(state, stamp / 1000)
    delays = sorted(seen[state] - at for state, at in posted.items() if state in seen)
    lost = sum(1 for state in posted if state not in seen)
    context.close()
    if not delays:
        print("POST to DOM: the page showed none of the steps")
        return
    p99 = delays[min(len(delays) - 1, int(0.99 * len(delays)))]
    reached = sum(sent.values()) / robots / seconds  # below --rate when the monitor (or this machine) cannot keep up
    how = "a new connection per POST" if new_connections else "one kept-alive connection per robot"
    print(f"POST to DOM, {robots} robots x {rate:g} steps/s for {seconds:g} s ({how}; reached {reached:.1f} steps/s "
          f"per robot): p50 {statistics.median(delays) * 1000:.0f} ms, p99 {p99 * 1000:.0f} ms over {len(delays)} steps "
          f"(goal p99 <= 250 ms); not shown: {lost}; the monitor's CPU per POST {cpu * 1000 / max(1, sum(sent.values())):.2f} ms "
          f"(busy {cpu / wall:.0%} of a core; the robots' process {own / wall:.0%}; load average {os.getloadavg()[0]:.1f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=300)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--robots", type=int, default=20)
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--seconds", type=float, default=15.0)
    parser.add_argument("--new-connections", action="store_true",
                        help="open a connection per POST (as urllib does) instead of keeping one per robot")
    parser.add_argument("--no-load", action="store_true", help="skip the load to first lit state")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        (folder / "specs").mkdir()
        sizes = {"small_chain": 3, "big_chain": args.states}
        for sm_id, count in sizes.items():
            (folder / "specs" / f"{sm_id}.toml").write_text(chain_spec(sm_id, count))
        process, url = start_monitor(folder)
        try:
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
                try:
                    if not args.no_load:
                        first_lit(browser, url, sizes, args.repeat)
                    if args.robots:
                        post_to_dom(browser, url, args.robots, args.rate, args.seconds, args.new_connections, process.pid)
                finally:
                    browser.close()
        finally:
            process.terminate()
            process.wait(timeout=30)


if __name__ == "__main__":
    main()
