"""``smdl run --store`` and ``--resume`` (issue 14): real runs of deterministic fake states."""

from __future__ import annotations

import json
import os
import select
import signal
import sqlite3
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


def smdl(*args, timeout=120):
    return subprocess.run([sys.executable, "-m", "smdl", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout)


def run(spec, db, *more):
    return smdl("run", spec, "--path", TESTS, "--store", db, "--robot", "bot", "-q", *more)


def steps(db, run_id):
    with open_store(str(db)) as store:
        return [json.loads(body) for _, body in store.events(run_id)]


def states(events):
    """The states entered, in order: each transition's source."""
    return [event["state"] for event in events if event["event"] == "transition"]


def test_a_run_is_stored_with_its_events_and_a_checkpoint_per_step(spec, tmp_path):
    db, events = tmp_path / "runs.db", tmp_path / "run.jsonl"
    done = run(spec, db, "--events", events)
    assert done.returncode == 0, done.stderr
    with open_store(str(db)) as store:
        (row,) = store.runs()
        assert (row.robot, row.sm_id, row.result, row.outcome, row.state) == ("bot", "counter", "FINISHED", "DONE", "C")
        assert row.spec_path == str(spec) and row.resumed_from is None
        stored = [body for _, body in store.events(row.run_id)]
        assert stored == events.read_text().splitlines()  # exactly the events file's lines
        assert row.last_seq == len(stored) - 1
        checkpoints = store.db.execute("SELECT seq, path, userdata FROM checkpoints ORDER BY seq").fetchall()
        newest = store.checkpoint(row.run_id)
    # one checkpoint per step the recorder committed (the steps of a batch share one transaction, whose
    # newest checkpoint is the only one a reader could ever see); each is the step's own
    expected = {0: ([["A"]], {}), 1: ([["A"]], {"n": 1, "seen": [1]}), 2: ([["A"]], {"n": 2, "seen": [1, 2]}),
                3: ([["GATE"]], {"n": 3, "seen": [1, 2, 3]}), 4: ([["C"]], {"n": 3, "seen": [1, 2, 3]}),
                5: ([["C"]], {"n": 4, "seen": [1, 2, 3, 4]}), 6: ([["C"]], {"n": 5, "seen": [1, 2, 3, 4, 5]})}
    assert checkpoints
    for seq, path, userdata in checkpoints:
        assert (json.loads(path), json.loads(userdata)) == expected[seq]
    assert (newest.seq, newest.paths, newest.userdata) == (6, [["C"]], expected[6][1])  # C's last entry


def test_spec_sha256_is_the_validation_service_digest(spec, tmp_path):
    from smdl.validate import Session, Source

    db = tmp_path / "runs.db"
    assert run(spec, db).returncode == 0
    with open_store(str(db)) as store:
        assert store.runs()[0].spec_sha256 == Session().validate(Source(str(spec))).digest


def test_a_checkpoint_names_the_userdata_keys_json_cannot_hold(tmp_path):
    spec = tmp_path / "odd.toml"
    spec.write_text('sm_id = "odd"\nstates = ["U", "A"]\noutcomes = ["DONE"]\n'
                    '[state_descriptions.U]\nstate_module_name = "store_support.states"\nstate_class_name = '
                    '"Unstorable"\ninitial_state = true\n[state_descriptions.U.transitions]\nnext = "A"\n'
                    '[state_descriptions.A]\nstate_module_name = "store_support.states"\nstate_class_name = "Count"\n'
                    '[state_descriptions.A.arguments]\nevery = 1\n[state_descriptions.A.transitions]\nnext = "DONE"\n')
    db = tmp_path / "runs.db"
    assert run(spec, db).returncode == 0
    with open_store(str(db)) as store:
        seq, path, userdata, unsaved = store.db.execute(
            "SELECT seq, path, userdata, unsaved FROM checkpoints ORDER BY seq DESC LIMIT 1").fetchone()
    assert (json.loads(path), json.loads(userdata), json.loads(unsaved)) == ([["A"]], {"ok": 1}, ["handle"])


def test_a_store_that_cannot_be_opened_does_not_stop_the_run(spec, tmp_path):
    db, events = tmp_path / "junk.db", tmp_path / "run.jsonl"
    db.write_bytes(b"not a database" * 100)
    done = run(spec, db, "--events", events)
    assert done.returncode == 0
    assert done.stderr.count("not a SQLite database") == 1 and "goes on without its store" in done.stderr
    assert events.read_text().count("\n") == 9


@pytest.mark.slow  # waits out SQLite's 5 s busy timeout
def test_a_store_that_fails_mid_run_is_said_once_and_changes_nothing(spec, tmp_path):
    db, events = tmp_path / "runs.db", tmp_path / "run.jsonl"
    open_store(str(db)).close()
    lock = sqlite3.connect(db, timeout=0)
    lock.execute("BEGIN EXCLUSIVE")  # another process holds the store: every write of the run fails
    try:
        done = smdl("run", spec, "--path", TESTS, "--store", db, "--events", events, "-q")
    finally:
        lock.rollback()
        lock.close()
    assert done.returncode == 0
    assert done.stderr.count("the run store stopped recording") == 1, done.stderr
    assert events.read_text().count("\n") == 9


def test_a_postgresql_store_that_cannot_be_reached_leaves_the_run_alone_but_not_a_resume(spec):
    from store_support.postgres import free_port

    url = f"postgresql://me:s3cret@127.0.0.1:{free_port()}/runs"
    done = run(spec, url)
    assert done.returncode == 0, done.stderr
    assert "cannot connect to the PostgreSQL store" in done.stderr and "the run goes on without its store" in done.stderr
    assert "s3cret" not in done.stderr
    resumed = run(spec, url, "--resume", "last")
    assert resumed.returncode == 2 and "--resume: cannot connect to the PostgreSQL store" in resumed.stderr


def test_resume_needs_a_store(spec):
    done = smdl("run", spec, "--resume", "last")
    assert done.returncode == 2 and "--resume needs --store" in done.stderr


def gated(tmp_path):
    signal_fifo, wait_fifo = tmp_path / "signal", tmp_path / "wait"
    os.mkfifo(signal_fifo)
    os.mkfifo(wait_fifo)
    return signal_fifo, wait_fifo


def stored_up_to_gate(db, within_s=120.0, where=("GATE",), runs=1):
    """Wait until the store holds GATE's checkpoint (``where``: its path): the recorder writes from its
    own thread, so the state may start before its step is committed (a condition with a deadline, not
    a delay)."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        with sqlite3.connect(db) as reader:
            try:
                rows = reader.execute("SELECT c.path FROM checkpoints c JOIN runs r USING (run_id) "
                                      "ORDER BY r.started DESC, c.seq DESC LIMIT 1").fetchall()  # the newest run's
                if reader.execute("SELECT COUNT(*) FROM runs").fetchone()[0] < runs:
                    rows = []
            except sqlite3.OperationalError:  # not created yet
                rows = []
        if rows and json.loads(rows[0][0]) == [list(where)]:
            return
        time.sleep(0.01)
    raise AssertionError("the store never held GATE's checkpoint")


def kill_in_gate(spec, db, tmp_path, events, gate="GATE", where=("GATE",), said=b"in 3\n", more=()):
    """Start a run, wait until the state at path ``gate`` runs (it says so on a FIFO) and the store
    holds the checkpoint at ``where``, kill -9 it there."""
    signal_fifo, wait_fifo = gated(tmp_path)
    reader = os.open(signal_fifo, os.O_RDONLY | os.O_NONBLOCK)
    process = subprocess.Popen(
        [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--store", str(db), "--robot", "bot",
         "-q", "--events", str(events), "--set", f"{gate}.signal={signal_fifo}", "--set", f"{gate}.wait={wait_fifo}", *more],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        ready, _, _ = select.select([reader], [], [], 120)
        assert ready, f"{gate} never ran"
        assert os.read(reader, 100) == said
        stored_up_to_gate(db, where=where, runs=2 if "--resume" in more else 1)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(60)
        os.close(reader)
    assert process.returncode == -signal.SIGKILL


def test_kill_9_mid_state_then_resume_completes_the_run(spec, tmp_path):
    db = tmp_path / "runs.db"
    reference = tmp_path / "whole.db"
    assert run(spec, reference).returncode == 0
    with open_store(str(reference)) as store:
        whole = steps(reference, store.runs()[0].run_id)

    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl")
    with open_store(str(db)) as store:
        (first,) = store.runs()
        assert (first.finished, first.state) == (None, "GATE")
        point = store.checkpoint(first.run_id)
        assert (point.paths, point.userdata, point.unsaved) == ([["GATE"]], {"n": 3, "seen": [1, 2, 3]}, [])
    resumed = run(spec, db, "--resume", "last")
    assert resumed.returncode == 0, resumed.stderr
    with open_store(str(db)) as store:
        second = store.runs()[0]
        assert second.resumed_from == first.run_id and second.run_id != first.run_id
        assert (second.result, second.outcome) == ("FINISHED", "DONE")
    before, after = states(steps(db, first.run_id)), states(steps(db, second.run_id))
    assert before == ["A", "A", "A"] and after[0] == "GATE"  # GATE was interrupted and runs again
    assert before + after == states(whole)
    final = steps(db, second.run_id)[-1]
    assert final["userdata"] == whole[-1]["userdata"] == {"n": 6, "seen": [1, 2, 3, 4, 5, 6]}


def test_resume_by_run_id_and_a_success_is_not_resumed(spec, tmp_path):
    db = tmp_path / "runs.db"
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl")
    with open_store(str(db)) as store:
        first = store.runs()[0].run_id
    assert run(spec, db, "--resume", first).returncode == 0
    with open_store(str(db)) as store:
        second = store.runs()[0].run_id
    again = run(spec, db, "--resume", second)
    assert again.returncode == 2 and "finished with the success outcome `DONE`" in again.stderr
    nothing = run(spec, db, "--resume", "last")
    assert nothing.returncode == 2 and "no unfinished or failed run" in nothing.stderr
    unknown = run(spec, db, "--resume", "nope")
    assert unknown.returncode == 2 and "no such run" in unknown.stderr


def test_resume_refuses_a_changed_spec_unless_forced(spec, tmp_path):
    db = tmp_path / "runs.db"
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl")
    spec.write_text(SPEC.replace("every = 6", "every = 5"))
    refused = run(spec, db, "--resume", "last")
    assert refused.returncode == 2 and "the spec has changed since run" in refused.stderr
    forced = run(spec, db, "--resume", "last", "--force")
    assert forced.returncode == 0 and "resuming anyway" in forced.stderr


def test_resume_refuses_a_partial_checkpoint_unless_forced(spec, tmp_path):
    db = tmp_path / "runs.db"
    kill_in_gate(spec, db, tmp_path, tmp_path / "first.jsonl")
    with open_store(str(db)) as store:
        store.db.execute("UPDATE checkpoints SET unsaved = '[\"handle\"]'")
    refused = run(spec, db, "--resume", "last")
    assert refused.returncode == 2 and "checkpoint is partial: userdata `handle`" in refused.stderr
    assert run(spec, db, "--resume", "last", "--force").returncode == 0


def test_resume_of_a_damaged_store_is_a_clear_usage_error(spec, tmp_path):
    db = tmp_path / "runs.db"
    db.write_bytes(b"garbage" * 200)
    done = run(spec, db, "--resume", "last")
    assert done.returncode == 2 and "not a SQLite database" in done.stderr and "Traceback" not in done.stderr


def test_a_composed_run_is_stored_with_paths(tmp_path):
    from store_support import NESTED

    spec, db, events = tmp_path / "nested.toml", tmp_path / "runs.db", tmp_path / "run.jsonl"
    spec.write_text(NESTED)
    done = run(spec, db, "--events", events)
    assert done.returncode == 0, done.stderr
    with open_store(str(db)) as store:
        (row,) = store.runs()
        assert (row.result, row.outcome, row.state) == ("FINISHED", "DONE", "LAST")
        assert [body for _, body in store.events(row.run_id)] == events.read_text().splitlines()
        named = [state for (state,) in store.db.execute("SELECT state FROM events WHERE event = 'transition' "
                                                        "ORDER BY seq")]
        assert "OUTER/A" in named


def test_kill_9_mid_batch_leaves_no_checkpoint_past_the_stored_events(tmp_path):
    spec, db = tmp_path / "forever.toml", tmp_path / "runs.db"
    spec.write_text(SPEC.replace('every = 6', 'every = 1000000000').replace(
        'state_class_name = "Count"\ninitial_state = true', 'state_class_name = "Count"\ninitial_state = true\n'
        '[state_descriptions.A.arguments]\nevery = 1000000000'))
    process = subprocess.Popen([sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--store",
                                str(db), "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:  # a condition with a deadline: the store holds some steps
            with sqlite3.connect(db) as reader:
                try:
                    count = reader.execute("SELECT COUNT(*) FROM checkpoints").fetchone()[0]
                except sqlite3.OperationalError:
                    count = 0
            if count >= 3:
                break
            time.sleep(0.01)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(60)
    with open_store(str(db)) as store:
        (row,) = store.runs()
        point = store.checkpoint(row.run_id)
        seqs = [seq for seq, _ in store.events(row.run_id)]
    assert row.finished is None and point is not None
    assert seqs == list(range(len(seqs)))  # no gap: each batch was one transaction
    assert point.seq <= seqs[-1] == row.last_seq
    assert point.paths == [["A"]] and point.userdata["n"] == point.seq  # A entered with n = its step number


def test_events_over_the_store_file_is_refused(spec, tmp_path):
    db = tmp_path / "runs.db"
    assert run(spec, db).returncode == 0
    done = run(spec, db, "--events", db)
    assert done.returncode == 2 and "the run store's own file" in done.stderr
    with open_store(str(db)) as store:
        assert len(store.runs()) == 1  # the store is whole


def test_the_store_keeps_the_events_files_lines_as_bodies(tmp_path):
    """With --events the recorder stores the very lines the events file got (values JSON cannot hold
    rewritten the same way), without encoding them again."""
    import io

    from smdl.runtime.events import EventWriter
    from smdl.runtime.table import Userdata
    from smdl.store.recorder import Recorder
    from smdl.store.sqlite import SQLiteStore

    file = io.BytesIO()
    writer = EventWriter(io.BufferedWriter(file))  # a binary stream: lines as an events file gets them
    recorder = Recorder(SQLiteStore(str(tmp_path / "runs.db")), Userdata({}), "bot", frozenset({"DONE"}),
                        lines=writer)
    events = [{"event": "started", "seq": 0, "stamp": 1.0, "run_id": "r1", "sm_id": "sm", "initial": "A",
               "transitions": []},
              {"event": "feedback", "seq": 1, "stamp": 2.0, "state": "A", "message": float("nan")},
              {"event": "transition", "seq": 2, "stamp": 3.0, "state": "A", "outcome": "next", "target": "DONE",
               "duration_s": 2.0}]
    for event in events:
        writer(event)
        recorder(event)
    recorder.close()
    writer.stream.flush()
    with open_store(str(tmp_path / "runs.db")) as store:
        bodies = [body for _, body in store.events("r1")]
    assert bodies == file.getvalue().decode().splitlines()
    assert json.loads(bodies[1])["message"] == "NaN"
