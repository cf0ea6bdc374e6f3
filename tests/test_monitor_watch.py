"""``smdl monitor --watch``: tailing events files as they are written (issue 14), one poll at a time."""

from __future__ import annotations

import io
import json
import os

import pytest
from monitor_support import body, finished, started, step

from smdl.monitor import watch
from smdl.monitor.access import Locked
from smdl.monitor.watch import Watcher, watched_files
from smdl.store import open_store


@pytest.fixture
def store(tmp_path):
    opened = open_store(str(tmp_path / "runs.db"))
    yield Locked(opened)
    opened.close()


@pytest.fixture
def told():
    return []


@pytest.fixture
def err():
    return io.StringIO()


def watcher(store, paths, told, err, robot="lab"):
    return Watcher(store, [str(p) for p in paths], robot, told.append, err=err)


def seqs(store, run_id="r1"):
    return [seq for seq, _ in store.events(run_id)]


def test_complete_lines_are_stored_and_a_line_being_written_waits_for_its_newline(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started(), step(1, "A", "B")) + step(2, "B", "A").encode()[:20])
    tail = watcher(store, [path], told, err)
    assert tail.poll() == 2 and seqs(store) == [0, 1]
    with open(path, "ab") as handle:
        handle.write(step(2, "B", "A").encode()[20:] + b"\n")
    assert tail.poll() == 1 and seqs(store) == [0, 1, 2]
    assert tail.poll() == 0  # nothing new
    assert err.getvalue() == ""


def test_lines_of_later_turns_belong_to_the_run_of_the_started_line(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started()))
    tail = watcher(store, [path], told, err)
    tail.poll()
    with open(path, "ab") as handle:
        handle.write(body(step(1, "A", "B"), finished(seq=2)))
    assert tail.poll() == 2
    assert store.run("r1").result == "FINISHED"
    assert told == [{"r1": [0]}, {"r1": [1, 2]}]  # what the streams are told


def test_a_folder_is_watched_for_jsonl_files_new_ones_included(tmp_path, store, told, err):
    folder = tmp_path / "events"
    (folder / "sub").mkdir(parents=True)
    (folder / "a.jsonl").write_bytes(body(started("a")))
    (folder / "notes.txt").write_bytes(body(started("txt")))
    (folder / "sub" / "deep.jsonl").write_bytes(body(started("deep")))
    tail = watcher(store, [folder], told, err)
    assert tail.poll() == 1
    (folder / "b.jsonl").write_bytes(body(started("b")))
    assert tail.poll() == 1
    assert sorted(r.run_id for r in store.runs()) == ["a", "b"]
    assert watched_files([str(folder)]) == [str(folder / "a.jsonl"), str(folder / "b.jsonl")]


def test_a_file_truncated_for_the_next_run_is_read_again_from_its_start(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started("first"), step(1, "A", "B"), step(2, "B", "A")))
    tail = watcher(store, [path], told, err)
    tail.poll()
    path.write_bytes(body(started("second")))  # shorter: smdl run --events truncates it
    assert tail.poll() == 1
    assert sorted(r.run_id for r in store.runs()) == ["first", "second"]


def test_a_file_replaced_by_another_is_read_from_its_start(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started("first")))
    tail = watcher(store, [path], told, err)
    tail.poll()
    other = tmp_path / "new.tmp"
    other.write_bytes(body(started("second"), step(1, "A", "B"), step(2, "B", "A")))
    os.replace(other, path)
    assert tail.poll() == 3


def test_a_file_with_two_runs_stores_each_under_its_own_run(tmp_path, store, told, err):
    path = tmp_path / "runs.jsonl"
    path.write_bytes(body(started("one"), step(1, "A", "B"), started("two"), step(1, "A", "A")))
    watcher(store, [path], told, err).poll()
    assert store.run("one").state == "B" and store.run("two").state == "A"


def test_bad_lines_are_said_with_their_file_and_line_and_the_good_ones_kept(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started(), "{broken", step(1, "A", "B")))
    assert watcher(store, [path], told, err).poll() == 2
    assert f"{path}:2: not JSON" in err.getvalue()


def test_a_line_longer_than_the_cap_is_skipped(tmp_path, store, told, err, monkeypatch):
    monkeypatch.setattr(watch, "MAX_LINE", 300)
    path = tmp_path / "run.jsonl"
    huge = json.dumps({"event": "feedback", "seq": 1, "stamp": 1.0, "feedback": "x" * 1000})
    path.write_bytes(body(started()) + huge.encode()[:500])
    tail = watcher(store, [path], told, err)
    tail.poll()
    with open(path, "ab") as handle:
        handle.write(huge.encode()[500:] + b"\n" + body(step(2, "A", "B")))
    tail.poll()
    assert seqs(store) == [0, 2] and "longer than 300 bytes" in err.getvalue()


def test_a_run_a_robot_posted_first_stays_that_robots(tmp_path, store, told, err):
    store.ingest(body(started(), step(1, "A", "B")).splitlines(), "r1")
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started(), step(1, "A", "B"), step(2, "B", "A")))
    assert watcher(store, [path], told, err).poll() == 1
    assert store.run("r1").robot == "r1" and seqs(store) == [0, 1, 2]
    assert err.getvalue() == ""


def test_a_robot_posting_a_run_the_watch_stored_first_stores_nothing_twice(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started(), step(1, "A", "B")))
    watcher(store, [path], told, err).poll()
    report = store.ingest(body(started(), step(1, "A", "B")).splitlines(), "r1")
    assert (report.stored, report.duplicates, report.rejected) == (0, 2, [])


def test_a_vanished_file_is_forgotten(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started()))
    tail = watcher(store, [path], told, err)
    tail.poll()
    path.unlink()
    assert tail.poll() == 0 and tail.tails == {}


def test_the_thread_starts_and_stops(tmp_path, store, told, err):
    path = tmp_path / "run.jsonl"
    path.write_bytes(body(started()))
    tail = Watcher(store, [str(path)], "lab", told.append, interval_s=0.01, err=err)
    tail.start()
    try:
        import time

        deadline = time.monotonic() + 30
        while not told and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        tail.stop()
    assert told and not tail.thread.is_alive()
