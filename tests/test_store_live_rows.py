"""A live run's write path as plain values: the recorder queues each step's values one by one (no
container the garbage collector counts), the writer hands the store a batch as columns
(``Store.record_rows``), and SQLite inserts them with few, large statements whose last one is
filled up with its last row again.

``insert_rows`` must store exactly what ``executemany`` of one row at a time stores, at every size
around its statement sizes; SQLite's ``record_rows`` must leave the store as the interface's own
``record_rows`` (through ``record``, as PostgreSQL's does) leaves it; and the checkpoint a batch
stores must stay the newest step's, a mas bridge's checkpoint inside the batch included.
"""

from __future__ import annotations

import gc
import json
import sqlite3

import pytest
from store_support.recording import Gated, rows, started, step

from smdl.runtime.table import Userdata
from smdl.store.base import Store
from smdl.store.recorder import WIDTH, Recorder
from smdl.store.sqlite import LIVE_ROWS, SQLiteStore, insert_rows


def columns(found: list[tuple]) -> list[list]:
    return [[row[at] for row in found] for at in range(1, 6)]


@pytest.mark.parametrize("count", [0, 1, 2, 3, 5, 63, 64, 65, LIVE_ROWS - 1, LIVE_ROWS, LIVE_ROWS + 1,
                                   2 * LIVE_ROWS + 300])
def test_live_inserts_store_what_one_row_at_a_time_stores(tmp_path, count):
    one, live = SQLiteStore(str(tmp_path / "one.db")), SQLiteStore(str(tmp_path / "live.db"))
    for store in (one, live):
        store.db.execute("INSERT INTO runs(run_id, robot, sm_id, started, started_event) VALUES ('r', 'b', 'm', 1, '{}')")
        store.db.execute("INSERT INTO events VALUES ('r', 1, 0.5, 'transition', NULL, 'first')")  # kept: OR IGNORE
    wanted = rows("r", count)
    one.db.executemany("INSERT OR IGNORE INTO events(run_id, seq, stamp, event, state, body) VALUES (?, ?, ?, ?, ?, ?)",
                       wanted)
    insert_rows(live.db, "r", columns(wanted))
    table = "SELECT run_id, seq, stamp, event, state, body FROM events ORDER BY seq"
    assert live.db.execute(table).fetchall() == one.db.execute(table).fetchall()
    assert live.db.execute("SELECT COUNT(*) FROM events").fetchone()[0] == max(count, 1)  # no padding row stored
    one.close()
    live.close()





def test_a_queued_step_is_plain_values_the_garbage_collector_never_counts(tmp_path):
    store = Gated(str(tmp_path / "runs.db"))
    board = Userdata({"goal": [1.5, 2.5], "n": 0})
    recorder = Recorder(store, board, "bot", frozenset({"DONE"}))
    recorder(started())
    for seq in range(1, 2001):
        board["n"] = seq
        recorder(step(seq, "A" if seq % 2 else "B", "B" if seq % 2 else "A"))
    queued = list(recorder.queue)  # what the writer, held at its first write, has not taken yet
    assert queued and len(queued) % WIDTH == 0
    steps = queued[WIDTH:] if queued[3] == "started" else queued  # `started` carries its event
    assert steps and not any(gc.is_tracked(value) for value in steps)
    store.gate.set()
    recorder.close()
    with sqlite3.connect(tmp_path / "runs.db") as db:
        assert db.execute("SELECT COUNT(*), MAX(seq) FROM events").fetchone() == (2001, 2000)
        seq, path, userdata = db.execute("SELECT seq, path, userdata FROM checkpoints ORDER BY seq DESC").fetchone()
        assert (seq, json.loads(path), json.loads(userdata)) == (2000, [["A"]], {"goal": [1.5, 2.5], "n": 2000})
        assert db.execute("SELECT state, last_seq FROM runs").fetchone() == ("A", 2000)
    db.close()


def test_a_mas_bridge_checkpoint_inside_a_batch_is_no_row_and_the_newest_checkpoint_wins(tmp_path):
    store = Gated(str(tmp_path / "runs.db"))
    board = Userdata({"n": 0})
    recorder = Recorder(store, board, "bot", frozenset({"DONE"}))
    recorder(started())
    recorder(step(1, "A", "B"))
    board["n"] = 1
    recorder.save_now()  # B saves itself mid-state: a checkpoint of B with n = 1, no event
    recorder(step(2, "B", "A"))
    board["n"] = 2
    recorder(step(3, "A", None))  # A stops without a transition: no checkpoint; A's of seq 2 stays
    store.gate.set()
    recorder.close()
    with sqlite3.connect(tmp_path / "runs.db") as db:
        assert [seq for (seq,) in db.execute("SELECT seq FROM events ORDER BY seq")] == [0, 1, 2, 3]
        newest = db.execute("SELECT seq, path, userdata FROM checkpoints ORDER BY seq DESC LIMIT 1").fetchone()
        assert (newest[0], json.loads(newest[1]), json.loads(newest[2])) == (2, [["A"]], {"n": 1})
        assert db.execute("SELECT state, last_seq FROM runs").fetchone() == ("A", 3)
    db.close()
    # the bridge's checkpoint as the batch's last item: it is the one stored
    store = Gated(str(tmp_path / "two.db"))
    board = Userdata({"n": 0})
    recorder = Recorder(store, board, "bot", frozenset({"DONE"}))
    recorder(started("r2"))
    recorder(step(1, "A", "B"))
    board["n"] = 5
    recorder.save_now()
    store.gate.set()
    recorder.close()
    with open_checkpoint(tmp_path / "two.db", "r2") as point:
        assert (point.seq, point.paths, point.userdata) == (1, [["B"]], {"n": 5})


class open_checkpoint:  # noqa: N801 -- a context manager read like a function
    def __init__(self, path, run_id) -> None:
        self.store = SQLiteStore(str(path))
        self.run_id = run_id

    def __enter__(self):
        return self.store.checkpoint(self.run_id)

    def __exit__(self, *exc) -> None:
        self.store.close()


def test_sqlites_record_rows_leaves_the_store_as_the_interfaces_record_rows_does(tmp_path):
    """SQLite's own ``record_rows`` (one statement for the runs row, inserts of many rows) against the
    interface's (each event given to ``record``, as PostgreSQL's is): the same rows, runs row, checkpoint."""
    batches = [
        [step(1, "A", "B"), {"event": "warning", "seq": 2, "stamp": 3.0, "state": "B", "message": "hm"},
         step(3, "B", "A")],
        [step(4, "A", None)],  # a stop: the runs row keeps the state it stopped in
        [step(5, "A", "B"), {"event": "finished", "seq": 6, "stamp": 7.0, "sm_id": "sm", "result": "FINISHED",
                             "outcome": "DONE", "state": "B"}],
    ]
    stores = []
    for name, record in (("fast", SQLiteStore.record_rows), ("plain", Store.record_rows)):
        store = SQLiteStore(str(tmp_path / f"{name}.db"))
        store.begin_run(started(), json.dumps(started()), "bot", None, None, None)
        for number, batch in enumerate(batches):
            found = [("r1", e["seq"], e["stamp"], e["event"], e.get("state"), json.dumps(e)) for e in batch]
            moves = [(e, json.dumps(e)) for e in batch if e["event"] == "transition"][-1:] + \
                [(e, json.dumps(e)) for e in batch if e["event"] == "finished"]
            record(store, "r1", columns(found), moves, [(batch[-1]["seq"], [["B"]], json.dumps({"n": number}), [])])
        stores.append(store)
    fast, plain = stores
    for query in ("SELECT * FROM events ORDER BY seq", "SELECT * FROM runs", "SELECT * FROM checkpoints ORDER BY seq"):
        assert fast.db.execute(query).fetchall() == plain.db.execute(query).fetchall(), query
    assert fast.run("r1").state == "B" and fast.run("r1").result == "FINISHED"
    fast.close()
    plain.close()


class PlainRows(SQLiteStore):
    """SQLite with the interface's ``record_rows`` (each event given to ``record``, as PostgreSQL's is)."""

    record_rows = Store.record_rows


def test_a_recorder_leaves_the_same_store_through_either_record_rows(tmp_path):
    found = []
    for name, kind in (("fast", SQLiteStore), ("plain", PlainRows)):
        board = Userdata({"n": 0})
        recorder = Recorder(kind(str(tmp_path / f"{name}.db")), board, "bot", frozenset({"DONE"}))
        recorder(started())
        for seq in range(1, 50):
            board["n"] = seq
            recorder(step(seq, "A" if seq % 2 else "B", "B" if seq % 2 else "A"))
        recorder(step(50, "B", "DONE"))
        recorder({"event": "finished", "seq": 51, "stamp": 60.0, "sm_id": "sm", "result": "FINISHED",
                  "outcome": "DONE", "state": "B"})
        recorder.close()
        assert recorder.problem is None
        with sqlite3.connect(tmp_path / f"{name}.db") as db:
            found.append([db.execute(query).fetchall() for query in
                          ("SELECT * FROM events ORDER BY seq", "SELECT * FROM runs",
                           "SELECT seq, path, userdata FROM checkpoints ORDER BY seq DESC LIMIT 1")])
        db.close()
    assert found[0] == found[1]
