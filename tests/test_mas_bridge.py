"""The mas bridge (issue 14, design section 6): states that call mas_execution_manager's
``save_current_state()`` or read ``save_sm_state`` keep working; with a store the call writes a
checkpoint at that moment, without one nothing changes."""

from __future__ import annotations

import json
import os
import select
import signal
import sqlite3
import subprocess
import sys
import time

import pytest
from store_support import MAS
from store_support.states import Saver, SaverBase
from test_run_store import TESTS, gated, run, steps

from smdl.runtime.loading import Builder, bridge_saving
from smdl.store import open_store


@pytest.fixture(autouse=True)
def fresh_knowledge_base():
    SaverBase.saved.clear()
    yield
    SaverBase.saved.clear()


def build(bridge=None, **arguments):
    plan = {"SAVER": ("store_support.states", "Saver", arguments)}
    return Builder(plan, {"SAVER": Saver}, "sm", None, {}, bridge)("SAVER")


def test_without_a_store_nothing_is_bridged_and_save_sm_state_stays_false():
    state = build()
    assert state.save_sm_state is False
    state.save_current_state()
    assert SaverBase.saved == ["SAVER"]  # the class's own method, as before


def test_with_a_store_save_sm_state_is_true_and_saving_writes_a_checkpoint_then_does_what_it_did():
    calls: list[str] = []
    state = build(lambda: calls.append("checkpoint"))
    assert state.save_sm_state is True
    state.save_current_state()
    assert calls == ["checkpoint"] and SaverBase.saved == ["SAVER"]


def test_the_spec_and_the_run_context_still_decide_save_sm_state():
    assert build(lambda: None, save_sm_state=False).save_sm_state is False
    plan = {"SAVER": ("store_support.states", "Saver", {})}
    chosen = Builder(plan, {"SAVER": Saver}, "sm", None, {"save_sm_state": False}, lambda: None)("SAVER")
    assert chosen.save_sm_state is False


@pytest.mark.parametrize("state", [object(), 3, type("Slotted", (), {"__slots__": ()})()])
def test_objects_without_the_method_or_that_cannot_take_it_are_left_alone(state):
    bridge_saving(state, lambda: None)
    assert not hasattr(state, "save_current_state")


def test_a_slotted_state_with_the_method_keeps_its_own():
    class Slotted:
        __slots__ = ()
        done: list = []

        def save_current_state(self):
            Slotted.done.append(1)

    state = Slotted()
    bridge_saving(state, lambda: None)
    state.save_current_state()
    assert Slotted.done == [1]


def wait_for_checkpoint(db, wanted, within_s=120.0):
    """The newest checkpoint once ``wanted(paths, userdata)`` holds (a condition with a deadline)."""
    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        with sqlite3.connect(db) as reader:
            try:
                rows = reader.execute("SELECT path, userdata FROM checkpoints ORDER BY seq DESC LIMIT 1").fetchall()
            except sqlite3.OperationalError:
                rows = []
        if rows and wanted(json.loads(rows[0][0]), json.loads(rows[0][1])):
            return
        time.sleep(0.01)
    raise AssertionError("the store never held the checkpoint")


def test_save_current_state_writes_a_checkpoint_that_resume_starts_from(tmp_path):
    spec, db = tmp_path / "mas.toml", tmp_path / "runs.db"
    spec.write_text(MAS)
    signal_fifo, wait_fifo = gated(tmp_path)
    reader = os.open(signal_fifo, os.O_RDONLY | os.O_NONBLOCK)
    process = subprocess.Popen(
        [sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "--store", str(db), "--robot", "bot",
         "-q", "--set", f"SAVER.signal={signal_fifo}", "--set", f"SAVER.wait={wait_fifo}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        ready, _, _ = select.select([reader], [], [], 120)
        assert ready, "SAVER never ran"
        # the checkpoint the state saved: its path, and the userdata at that moment (marked, not yet after_save)
        wait_for_checkpoint(db, lambda paths, data: paths == [["SAVER"]] and "marked" in data)
    finally:
        process.send_signal(signal.SIGKILL)
        process.wait(60)
        os.close(reader)
    with open_store(str(db)) as store:
        (first,) = store.runs()
        point = store.checkpoint(first.run_id)
    assert point.paths == [["SAVER"]] and point.userdata == {"n": 3, "seen": [1, 2, 3], "marked": 1}
    resumed = run(spec, db, "--resume", "last")
    assert resumed.returncode == 0, resumed.stderr
    with open_store(str(db)) as store:
        second = store.runs()[0]
    final = steps(db, second.run_id)[-1]["userdata"]
    assert final == {"n": 4, "seen": [1, 2, 3, 4], "marked": 2, "after_save": True}


def test_without_a_store_a_state_that_saves_runs_as_before(tmp_path):
    spec = tmp_path / "mas.toml"
    spec.write_text(MAS)
    events = tmp_path / "run.jsonl"
    for extra in ((), ("--set", "SAVER.save_sm_state=true")):
        done = subprocess.run([sys.executable, "-m", "smdl", "run", str(spec), "--path", str(TESTS), "-q",
                               "--events", str(events), *extra], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, done.stderr
        final = json.loads(events.read_text().splitlines()[-1])
        assert final["userdata"]["marked"] == 1


def recorded(tmp_path, target, places):
    """A recorder fed a run's start and one step to ``target``, a state that saves (the bridge)
    after changing userdata; the store's newest checkpoint after the recorder closed."""
    from smdl.runtime.table import Userdata
    from smdl.store.recorder import Recorder
    from smdl.store.sqlite import SQLiteStore

    board = Userdata({"n": 1})
    recorder = Recorder(SQLiteStore(str(tmp_path / "runs.db")), board, "bot", frozenset({"DONE"}), places=places)
    recorder({"event": "started", "seq": 0, "stamp": 1.0, "run_id": "r1", "sm_id": "sm", "initial": "A",
              "transitions": []})
    recorder({"event": "transition", "seq": 1, "stamp": 2.0, "state": "A", "path": ["A"], "machine": "sm",
              "outcome": "next", "target": target, "duration_s": 1.0})
    board.n = 2  # the state runs, changes userdata, then saves
    recorder.save_now()
    recorder.close()
    with open_store(str(tmp_path / "runs.db")) as store:
        return store.checkpoint("r1")


def test_saving_writes_the_userdata_of_that_moment(tmp_path):
    from smdl.store.recorder import Places

    point = recorded(tmp_path, "B", Places({(): frozenset({"A", "B"})}, frozenset()))
    assert (point.seq, point.paths, point.userdata) == (1, [["B"]], {"n": 2})


def test_saving_inside_a_concurrence_keeps_the_checkpoint_it_was_entered_with(tmp_path):
    from smdl.store.recorder import Places

    point = recorded(tmp_path, "BOTH", Places({(): frozenset({"A", "BOTH"})}, frozenset({("BOTH",)})))
    assert (point.seq, point.paths, point.userdata) == (1, [["BOTH"]], {"n": 1})
