"""The monitor's figures (docs/commands/monitor.md, design contract section 9), as ratios measured in one run:

1. ``smdl run --monitor URL`` (and with ``--events FILE`` too) against ``smdl run --events FILE``, on a
   long machine of no-op states, a real ``smdl monitor`` process taking the events (goal <= 1.2x); also
   with the monitor down.
2. Ingest: batches of JSON lines POSTed to a real ``smdl monitor`` process (SQLite store) against a raw
   ``executemany`` of the same rows into the same tables (goal >= 0.3x).
3. ``--load``: R simulated robots sending E events/s each for S seconds to one monitor: events stored
   per second, lost and duplicated events, the monitor's RSS (the browser's delay is measured by the
   pages' benchmark).

Every run variant is a whole ``smdl run`` process, timed from start to exit, in turns with the others
so drift of the machine's load hits each alike, each once the monitor process is idle (what it still
stores of the round before would take the cores of the next variant); the best of ``--repeat`` rounds
is kept. Usage:

    python benchmarks/bench_monitor.py [--steps N] [--repeat R] [--events-per-batch B] [--load]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import select
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

from bench_store import SPEC, STATES  # the machine and its no-op states: the run store's benchmark's

SERVING = re.compile(r"serving (http://127\.0\.0\.1:\d+)/")

SINK = """
import http.server, json, sys


class Sink(http.server.BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"

    def do_POST(self):
        data = self.rfile.read(int(self.headers["Content-Length"]))
        answer = json.dumps({"stored": data.count(b"\\n"), "duplicates": 0, "conflicts": 0, "rejected": []}).encode()
        self.send_response(200)
        self.send_header("Content-Length", str(len(answer)))
        self.end_headers()
        self.wfile.write(answer)

    def log_message(self, *args):
        pass


server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Sink)
print(server.server_address[1], flush=True)
server.serve_forever()
"""


class NullSink:
    """A process that answers every POST with 200 and stores nothing: what the sender costs the run
    itself, without a monitor's store taking one of this machine's cores."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", SINK], stdout=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        self.url = f"http://127.0.0.1:{int(self.proc.stdout.readline())}"

    def stop(self) -> None:
        self.proc.kill()
        self.proc.wait()


class Monitor:
    """A real ``smdl monitor`` process on a free port."""

    def __init__(self, store: Path) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "smdl", "monitor", "--port", "0", "--store", str(store)],
                                     stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
        self.url = ""
        deadline = time.monotonic() + 60
        assert self.proc.stderr is not None
        while not self.url and time.monotonic() < deadline:
            ready, _, _ = select.select([self.proc.stderr], [], [], 1.0)
            if ready:
                line = self.proc.stderr.readline()
                match = SERVING.search(line)
                if match:
                    self.url = match.group(1)
                elif not line:
                    break
        if not self.url:
            self.stop()
            raise SystemExit("the monitor did not start")
        threading.Thread(target=self.proc.stderr.read, daemon=True).start()

    def rss_kib(self) -> int:
        with open(f"/proc/{self.proc.pid}/status") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        return 0

    def cpu_ticks(self) -> int:
        with open(f"/proc/{self.proc.pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime + stime

    def settle(self, timeout: float = 30.0) -> None:
        """Wait until the monitor uses no CPU for 0.5 s: what it still stores of the round before
        (and its WAL checkpoints) must not take the cores of the next variant, whichever it is."""
        end = time.monotonic() + timeout
        ticks = self.cpu_ticks()
        while time.monotonic() < end:
            time.sleep(0.5)
            now = self.cpu_ticks()
            if now == ticks:
                return
            ticks = now

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def timed_run(folder: Path, steps: int, *options: str) -> float:
    command = [sys.executable, "-m", "smdl", "run", str(folder / "spec.toml"), "-q", "--robot", "bench",
               "--userdata", '{"robot": "bench", "goal": [1.5, 2.5, 0.0]}', *options]
    env = {**os.environ, "BENCH_STEPS": str(steps)}
    env.pop("SMDL_MONITOR", None)
    start = time.perf_counter()
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    took = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(options) or 'events off'}: exit {done.returncode}\n{done.stderr}")
    return took


def run_ratios(folder: Path, steps: int, repeat: int) -> None:
    (folder / "spec.toml").write_text(SPEC)
    (folder / "bench_store_states.py").write_text(STATES)
    events = folder / "run.jsonl"
    monitor = Monitor(folder / "runs.db")
    sink = NullSink()
    try:
        delivered: dict[str, list[int]] = {}

        def stored() -> int:
            return int(json.load(urllib.request.urlopen(monitor.url + "/healthz", timeout=30))["stored"])

        def counting(name: str, *options: str):
            def variant() -> float:
                before = stored()
                took = timed_run(folder, steps, *options)
                time.sleep(1.0)  # a batch on its way when the run exited is still stored
                delivered.setdefault(name, []).append(stored() - before)
                return took
            return variant

        variants = {
            "events off": lambda: timed_run(folder, steps),
            "--events FILE": lambda: timed_run(folder, steps, "--events", str(events)),
            "--monitor URL": counting("--monitor URL", "--monitor", monitor.url),
            "--monitor URL --events FILE": counting("--monitor URL --events FILE", "--monitor", monitor.url,
                                                    "--events", str(events)),
            "--monitor (null sink) --events FILE": lambda: timed_run(folder, steps, "--monitor", sink.url,
                                                                     "--events", str(events)),
            "--monitor (down) --events FILE": lambda: timed_run(folder, steps, "--monitor", "http://127.0.0.1:9",
                                                                "--events", str(events)),
        }
        series: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(repeat):
            for name, variant in variants.items():
                monitor.settle()  # every variant starts with the monitor idle
                series[name].append(variant())
    finally:
        monitor.stop()
        sink.stop()
    best = {name: min(times) for name, times in series.items()}
    base = best["--events FILE"]
    print(f"smdl run, {steps:,} steps ({steps + 2:,} events), whole processes, best of {repeat}:")
    for name, seconds in best.items():
        live = ""
        if name in delivered:
            live = f"  live: {sum(delivered[name]) / len(delivered[name]) / (steps + 2):6.1%} of the events"
        print(f"  {name:37s} {seconds:8.3f} s  {seconds / base:5.2f}x --events FILE{live}")
    for name in ("--monitor URL", "--monitor URL --events FILE", "--monitor (null sink) --events FILE",
                 "--monitor (down) --events FILE"):
        short = ""
        if name in delivered and min(delivered[name]) < steps + 2:
            # a sender that gave up (the monitor fell behind) costs the run less: that ratio is no figure
            short = (f"; NOT A FIGURE: only {min(delivered[name]) / (steps + 2):.1%} of the events reached the "
                     "monitor in some round")
        print(f"{name} / --events FILE: {best[name] / base:.2f}x (goal <= 1.2x){short}")


def event_lines(run_id: str, count: int) -> list[bytes]:
    lines = [json.dumps({"event": "started", "seq": 0, "stamp": 1.0, "run_id": run_id, "sm_id": "bench",
                         "initial": "A", "transitions": [{"source": "A", "target": "B", "name": "go"}]}).encode()]
    for seq in range(1, count):
        lines.append(json.dumps({"event": "transition", "seq": seq, "stamp": 1.0 + seq * 1e-3,
                                 "state": "A" if seq % 2 else "B", "outcome": "go", "target": "B" if seq % 2 else "A",
                                 "duration_s": 1e-5}).encode())
    return lines


def post(url: str, lines: list[bytes], robot: str, run_id: str | None = None) -> dict:
    headers = {"X-Smdl-Robot": robot, "Content-Type": "application/x-ndjson"}
    if run_id:
        headers["X-Smdl-Run"] = run_id
    request = urllib.request.Request(url + "/api/events", data=b"\n".join(lines), headers=headers, method="POST")
    with urllib.request.urlopen(request, timeout=60) as answer:
        return json.load(answer)


def ingest_ratio(folder: Path, count: int, batch: int, repeat: int) -> None:
    from smdl.store.ingest import state_of
    from smdl.store.sqlite import SCHEMA_V1

    lines = event_lines("ingest", count)
    parsed = [json.loads(line) for line in lines]
    rows = [("ingest", e["seq"], e["stamp"], e["event"], state_of(e), line.decode()) for e, line in zip(parsed, lines, strict=True)]

    def raw() -> float:
        path = folder / "raw.db"
        for suffix in ("", "-wal", "-shm"):
            Path(str(path) + suffix).unlink(missing_ok=True)
        db = sqlite3.connect(path, isolation_level=None)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        db.executescript(SCHEMA_V1)
        db.execute("INSERT INTO runs(run_id, robot, sm_id, started, started_event) VALUES ('ingest', 'b', 'm', 1, '{}')")
        start = time.perf_counter()
        for first in range(0, len(rows), batch):
            db.execute("BEGIN")
            db.executemany("INSERT OR IGNORE INTO events VALUES (?, ?, ?, ?, ?, ?)", rows[first:first + batch])
            db.execute("COMMIT")
        took = time.perf_counter() - start
        db.close()
        return took

    def http(round_number: int) -> float:
        store = folder / f"http{round_number}.db"
        monitor = Monitor(store)
        try:
            start = time.perf_counter()
            for first in range(0, len(lines), batch):
                answer = post(monitor.url, lines[first:first + batch], "bench", "ingest")
                assert answer["stored"] == len(lines[first:first + batch]), answer
            return time.perf_counter() - start
        finally:
            monitor.stop()

    raws, https = [], []
    for number in range(repeat):
        raws.append(raw())
        https.append(http(number))
    best_raw, best_http = min(raws), min(https)
    print(f"ingest of {count:,} events in batches of {batch:,}, best of {repeat}:")
    print(f"  raw executemany   {count / best_raw:12,.0f} events/s")
    print(f"  POST /api/events  {count / best_http:12,.0f} events/s")
    print(f"ingest over HTTP / raw executemany: {best_raw / best_http:.2f}x (goal >= 0.3x)")


def load(folder: Path, robots: int, rate: float, seconds: float) -> None:
    """R robots, each the sender ``smdl run --monitor`` uses (smdl/runtime/send.py) fed E events a second."""
    from smdl.runtime.send import MonitorSender

    monitor = Monitor(folder / "load.db")
    senders = [MonitorSender(monitor.url, f"robot{index}") for index in range(robots)]
    offered = [0] * robots
    for index, sender in enumerate(senders):
        sender.offer({"event": "started", "seq": 0, "stamp": time.time(), "run_id": f"load{index}", "sm_id": "load",
                      "initial": "A", "transitions": [{"source": "A", "target": "A", "name": "go"}]}, None)
        offered[index] = 1
    start = time.perf_counter()
    stop_at = time.monotonic() + seconds
    peak = 0
    tick = 1.0 / rate
    next_tick = time.monotonic()
    while time.monotonic() < stop_at:  # every robot emits one event per tick
        for index, sender in enumerate(senders):
            sender.offer({"event": "transition", "seq": offered[index], "stamp": time.time(), "state": "A",
                          "outcome": "go", "target": "A", "duration_s": tick}, None)
            offered[index] += 1
        peak = max(peak, monitor.rss_kib())
        next_tick += tick
        time.sleep(max(0.0, next_tick - time.monotonic()))
    for sender in senders:  # every robot's run ends at once
        sender.done.set()
        sender.more.set()
    warnings = [warning for warning in (sender.close() for sender in senders) if warning]
    took = time.perf_counter() - start
    time.sleep(1.0)
    try:
        stored = lost = duplicated = 0
        for index in range(robots):
            events = json.load(urllib.request.urlopen(f"{monitor.url}/api/runs/load{index}/events", timeout=60))
            seqs = [e["seq"] for e in events]
            stored += len(seqs)
            duplicated += len(seqs) - len(set(seqs))
            lost += offered[index] - len(set(seqs))
        posts = json.load(urllib.request.urlopen(f"{monitor.url}/healthz", timeout=30))
    finally:
        monitor.stop()
    print(f"load: {robots} robots x {rate:g} events/s for {seconds:g} s, each with the sender of smdl run --monitor: "
          f"{stored / took:,.0f} events stored/s of {sum(offered) / took:,.0f} offered, lost {lost}, duplicated "
          f"{duplicated}, monitor RSS peak {peak / 1024:.0f} MiB (store: {posts['stored']:,} stored)"
          + (f"; {len(warnings)} robot(s) said: {warnings[0]}" if warnings else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--ingest-events", type=int, default=200_000)
    parser.add_argument("--events-per-batch", type=int, default=2_000)
    parser.add_argument("--load", action="store_true", help="also the load run (100 robots x 10 events/s, 60 s)")
    parser.add_argument("--robots", type=int, default=100)
    parser.add_argument("--rate", type=float, default=10.0)
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--only", choices=["run", "ingest", "load"], help="one part only")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        if args.only in (None, "run"):
            run_ratios(folder, args.steps, args.repeat)
        if args.only in (None, "ingest"):
            ingest_ratio(folder, args.ingest_events, args.events_per_batch, args.repeat)
        if args.load or args.only == "load":
            load(folder, args.robots, args.rate, args.seconds)


if __name__ == "__main__":
    main()
