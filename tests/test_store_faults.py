"""Faults of the run store (issue 14, design section 8): a slow store and a full disk never change
a run's exit code nor its events file; the run never waits for its store."""

from __future__ import annotations

import json
import os
import resource
import select
import signal
import sqlite3
import subprocess
import sys

import pytest
from store_support import SPEC
from test_run_store import TESTS, gated

from smdl.store import open_store


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "counter.toml"
    path.write_text(SPEC)
    return path


def test_a_run_does_not_wait_for_a_store_another_process_holds(spec, tmp_path):
    """The store is locked until the run is in GATE: the run got there all the same (it never waits
    for its store), and once the lock is gone it ends as it would have; its events file is whole."""
    db, events = tmp_path / "runs.db", tmp_path / "run.jsonl"
    open_store(str(db)).close()
    signal_fifo, wait_fifo = gated(tmp_path)
    reader = os.open(signal_fifo, os.O_RDONLY | os.O_NONBLOCK)
    lock = sqlite3.connect(db, timeout=0)
    lock.execute("BEGIN EXCLUSIVE")  # a slow store: every write of the run waits for this lock
    process = subprocess.Popen(
        [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--store", str(db), "-q",
         "--events", str(events), "--set", f"GATE.signal={signal_fifo}", "--set", f"GATE.wait={wait_fifo}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        ready, _, _ = select.select([reader], [], [], 120)
        assert ready, "GATE never ran"
        assert os.read(reader, 100) == b"in 3\n"  # three steps ran while the store could take none of them
        lock.rollback()
        with open(wait_fifo, "w") as pipe:
            pipe.write("go")
        _, stderr = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(60)
        lock.close()
        os.close(reader)
    assert process.returncode == 0, stderr
    lines = events.read_text().splitlines()
    assert len(lines) == 9 and json.loads(lines[-1])["result"] == "FINISHED"
    with open_store(str(db)) as store:
        rows = store.runs()
        stored = [body for _, body in store.events(rows[0].run_id)] if rows else []
    # the store took the run late, or said once that it gave up: never half of it silently
    assert stored == lines or stderr.count("the run store stopped recording") == 1, stderr


def limited(limit: int):
    """For a child: files may grow to ``limit`` bytes (a write past it fails, as on a full disk)."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # the write fails with EFBIG instead of killing
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return apply


def run_limited(spec, *options, limit=256 * 1024):
    return subprocess.run([sys.executable, "-B", "-m", "smdl", "run", str(spec), "--path", str(TESTS), "-q",
                           *map(str, options)], capture_output=True, text=True, timeout=300,
                          preexec_fn=limited(limit))


def test_a_full_disk_under_the_store_changes_neither_the_exit_code_nor_the_run(tmp_path):
    """A store that fills up mid-run (files may not grow past 256 KiB: the run's 20,000 steps need
    more) stops recording, says so once, and the run ends as it does without a store."""
    spec, db = tmp_path / "long.toml", tmp_path / "runs.db"
    spec.write_text(SPEC.replace("every = 6", "every = 20000"))
    bare = run_limited(spec)
    assert bare.returncode == 0, bare.stderr
    full = run_limited(spec, "--store", db)
    assert full.returncode == bare.returncode == 0, full.stderr
    assert full.stderr.count("the run store stopped recording") == 1, full.stderr
    assert "Traceback" not in full.stderr
    with open_store(str(db)) as store:  # what was stored before the disk filled is whole
        (row,) = store.runs()
        seqs = [seq for seq, _ in store.events(row.run_id)]
        assert seqs == list(range(len(seqs))) and 0 < len(seqs) < 20_000


def test_a_full_disk_keeps_the_exit_code_of_a_run_that_fails(tmp_path):
    """A run whose outcome is not a success keeps exit 1 when its store's disk fills up."""
    spec, db = tmp_path / "long.toml", tmp_path / "runs.db"
    spec.write_text(SPEC.replace("every = 6", "every = 20000").replace(
        'outcomes = ["DONE"]\nsuccess_outcomes = ["DONE"]', 'outcomes = ["DONE", "LOST"]\nsuccess_outcomes = ["LOST"]'))
    plain = run_limited(spec)
    stored = run_limited(spec, "--store", db)
    assert plain.returncode == stored.returncode == 1, (plain.stderr, stored.stderr)
    assert stored.stderr.count("the run store stopped recording") == 1
