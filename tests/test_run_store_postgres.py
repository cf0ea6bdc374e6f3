"""``smdl run --store postgresql://...`` and ``--resume`` on PostgreSQL (issue 14): real runs of the
deterministic fake states of tests/store_support, written through the recorder into a throwaway
cluster's database (tests/store_support/postgres.py). The SQLite side is tests/test_run_store.py.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from store_support import SPEC

from smdl.store import open_store

TESTS = Path(__file__).parent


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "counter.toml"
    path.write_text(SPEC)
    return path


def run(spec, url, *more):
    return subprocess.run([sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--store", url,
                           "--robot", "bot", "-q", *map(str, more)], capture_output=True, text=True, timeout=120)


def steps(url, run_id):
    with open_store(url) as store:
        return [json.loads(body) for _, body in store.events(run_id)]


def states(events):
    return [event["state"] for event in events if event["event"] == "transition"]


def test_smoke_smdl_run_writes_the_run_and_its_checkpoints_into_postgresql(spec, tmp_path, postgres_url):
    events = tmp_path / "run.jsonl"
    done = run(spec, postgres_url, "--events", events)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    with open_store(postgres_url) as store:
        (row,) = store.runs()
        assert (row.robot, row.sm_id, row.result, row.outcome, row.state) == ("bot", "counter", "FINISHED", "DONE", "C")
        assert row.spec_path == str(spec) and row.spec_sha256 and row.resumed_from is None
        stored = [json.loads(body) for _, body in store.events(row.run_id)]
        assert stored == [json.loads(text) for text in events.read_text().splitlines()]
        assert row.last_seq == len(stored) - 1 and store.gaps(row.run_id) == []
        newest = store.checkpoint(row.run_id)
        assert (newest.seq, newest.paths, newest.userdata) == (6, [["C"]], {"n": 5, "seen": [1, 2, 3, 4, 5]})


def kill_in_gate(spec, url, tmp_path):
    """Start a run, wait until GATE runs and its checkpoint is stored, then kill -9 it there."""
    signal_fifo, wait_fifo = tmp_path / "signal", tmp_path / "wait"
    os.mkfifo(signal_fifo)
    os.mkfifo(wait_fifo)
    reader = os.open(signal_fifo, os.O_RDONLY | os.O_NONBLOCK)
    process = subprocess.Popen(
        [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--store", url, "--robot", "bot",
         "-q", "--set", f"GATE.signal={signal_fifo}", "--set", f"GATE.wait={wait_fifo}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        ready, _, _ = select.select([reader], [], [], 120)
        assert ready, "GATE never ran"
        assert os.read(reader, 100) == b"in 3\n"
        deadline = time.monotonic() + 120  # the recorder writes from its own thread: wait for GATE's checkpoint
        with open_store(url) as store:
            while True:
                rows = store.runs()
                point = store.checkpoint(rows[0].run_id) if rows else None
                if point is not None and point.paths == [["GATE"]]:
                    break
                assert time.monotonic() < deadline, "the store never held GATE's checkpoint"
                time.sleep(0.01)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(60)
        os.close(reader)
    assert process.returncode == -signal.SIGKILL


@pytest.mark.slow
def test_kill_9_mid_state_then_resume_from_postgresql_completes_the_run(spec, tmp_path, postgres_cluster):
    reference = postgres_cluster.url(postgres_cluster.new_database())
    url = postgres_cluster.url(postgres_cluster.new_database())
    assert run(spec, reference).returncode == 0
    with open_store(reference) as store:
        whole = steps(reference, store.runs()[0].run_id)
    kill_in_gate(spec, url, tmp_path)
    with open_store(url) as store:
        (first,) = store.runs()
        assert (first.finished, first.state) == (None, "GATE")
        point = store.checkpoint(first.run_id)
        assert (point.paths, point.userdata, point.unsaved) == ([["GATE"]], {"n": 3, "seen": [1, 2, 3]}, [])
    resumed = run(spec, url, "--resume", "last")
    assert resumed.returncode == 0, resumed.stderr
    with open_store(url) as store:
        second = store.runs()[0]
        assert second.resumed_from == first.run_id and second.run_id != first.run_id
        assert (second.result, second.outcome) == ("FINISHED", "DONE")
    before, after = states(steps(url, first.run_id)), states(steps(url, second.run_id))
    assert before == ["A", "A", "A"] and after[0] == "GATE"
    assert before + after == states(whole)
    assert steps(url, second.run_id)[-1]["userdata"] == {"n": 6, "seen": [1, 2, 3, 4, 5, 6]}
    again = run(spec, url, "--resume", second.run_id)
    assert again.returncode == 2 and "finished with the success outcome" in again.stderr


@pytest.mark.slow
def test_a_run_and_an_import_of_its_file_store_each_event_once(spec, tmp_path, postgres_url):
    events = tmp_path / "run.jsonl"
    assert run(spec, postgres_url, "--events", events).returncode == 0
    imported = subprocess.run([sys.executable, "-m", "smdl", "runs", "import", str(events), "--store", postgres_url,
                               "--robot", "bot", "--format", "json"], capture_output=True, text=True, timeout=120)
    assert imported.returncode == 0, imported.stderr
    (report,) = json.loads(imported.stdout)
    assert (report["stored"], report["duplicates"], report["conflicts"]) == (0, 9, 0)
    other = subprocess.run([sys.executable, "-m", "smdl", "runs", "import", str(events), "--store", postgres_url,
                            "--robot", "intruder", "--format", "json"], capture_output=True, text=True, timeout=120)
    # another robot's import of the same file: every event is there already, the same (nothing is written)
    assert other.returncode == 0, other.stderr
    assert json.loads(other.stdout)[0]["duplicates"] == 9
    with open_store(postgres_url) as store:
        assert [row.robot for row in store.runs()] == ["bot"]
