"""The live run's write path made cheaper: multi-row inserts and marshal copies of the userdata.

``insert_events`` must store exactly what ``executemany`` of one row at a time did, at every
batch size around its statement sizes; the recorder's checkpoint, now a marshal copy taken at
the step and made JSON by the writer, must hold the userdata as it was at that step (not as a
later state changed it in place), name what JSON cannot hold, and take JSON at once for a
userdata marshal cannot copy.
"""

from __future__ import annotations

import json
import sqlite3

import pytest
from store_support.recording import Gated, rows, started, step

from smdl.runtime.table import Userdata
from smdl.store.recorder import Recorder
from smdl.store.sqlite import ROWS_PER_STATEMENT, SQLiteStore, insert_events


@pytest.mark.parametrize("count", [0, 1, 2, 3, ROWS_PER_STATEMENT - 1, ROWS_PER_STATEMENT, ROWS_PER_STATEMENT + 1,
                                   3 * ROWS_PER_STATEMENT + 77])
def test_multi_row_inserts_store_what_one_row_at_a_time_stores(tmp_path, count):
    one, many = SQLiteStore(str(tmp_path / "one.db")), SQLiteStore(str(tmp_path / "many.db"))
    for store in (one, many):
        store.db.execute("INSERT INTO runs(run_id, robot, sm_id, started, started_event) VALUES ('r', 'b', 'm', 1, '{}')")
    wanted = rows("r", count)
    # a seq stored before is kept (OR IGNORE), on both ways alike
    for store in (one, many):
        store.db.execute("INSERT INTO events VALUES ('r', 1, 0.5, 'transition', NULL, 'first')")
    one.db.executemany("INSERT OR IGNORE INTO events(run_id, seq, stamp, event, state, body) VALUES (?, ?, ?, ?, ?, ?)",
                       wanted)
    insert_events(many.db, [value for row in wanted for value in row])
    table = "SELECT run_id, seq, stamp, event, state, body FROM events ORDER BY seq"
    assert many.db.execute(table).fetchall() == one.db.execute(table).fetchall()
    assert many.db.execute("SELECT COUNT(*) FROM events").fetchone()[0] == max(count, 1)
    one.close()
    many.close()


def test_a_foreign_key_failure_of_a_multi_row_insert_is_an_error(tmp_path):
    store = SQLiteStore(str(tmp_path / "runs.db"))
    with pytest.raises(sqlite3.IntegrityError):
        insert_events(store.db, [value for row in rows("no-such-run", 5) for value in row])
    store.close()




def checkpoints(path) -> list[tuple]:
    with sqlite3.connect(path) as db:
        found = db.execute("SELECT seq, path, userdata, unsaved FROM checkpoints ORDER BY seq").fetchall()
    db.close()
    return [(seq, json.loads(paths), json.loads(data), json.loads(unsaved) if unsaved else None)
            for seq, paths, data, unsaved in found]



def test_a_checkpoint_holds_the_userdata_of_its_step_not_what_a_later_state_changed_in_place(tmp_path):
    board = Userdata({"goal": [1.5, 2.5], "pose": {"x": 1}})
    store = Gated(str(tmp_path / "runs.db"))
    recorder = Recorder(store, board, "bot", frozenset({"DONE"}))
    recorder(started())
    recorder(step(1, "A", "B"))  # B is entered with this userdata ...
    board["goal"].append(9.0)  # ... which B then changes in place, before the writer stored the step
    board["pose"]["x"] = 2
    store.gate.set()
    recorder.close()
    assert checkpoints(tmp_path / "runs.db")[-1] == (1, [["B"]], {"goal": [1.5, 2.5], "pose": {"x": 1}}, None)


def test_values_marshal_copies_but_json_cannot_hold_are_named_and_later_steps_take_json(tmp_path):
    board = Userdata({"ok": 1, "raw": b"\x00\x01", "tags": {"a"}, "nan": float("nan")})
    recorder = Recorder(SQLiteStore(str(tmp_path / "runs.db")), board, "bot", frozenset({"DONE"}))
    recorder(started())
    recorder(step(1, "A", "B"))
    recorder.close()
    assert checkpoints(tmp_path / "runs.db")[-1] == (1, [["B"]], {"ok": 1}, ["raw", "tags", "nan"])
    assert recorder.copies is False  # JSON at once from then on: a run's userdata rarely changes its kind


def test_a_userdata_marshal_cannot_copy_takes_json_at_once(tmp_path):
    class Handle:
        pass

    loop: list = [1]
    loop.append(loop)
    board = Userdata({"ok": 1, "handle": Handle()})
    recorder = Recorder(SQLiteStore(str(tmp_path / "runs.db")), board, "bot", frozenset({"DONE"}))
    recorder(started())
    recorder(step(1, "A", "B"))
    assert recorder.copies is False
    board["handle"] = 2  # JSON-able again: the next step's checkpoint is whole
    board["loop"] = None
    recorder(step(2, "B", "A"))
    recorder.close()
    assert checkpoints(tmp_path / "runs.db")[-1] == (2, [["A"]], {"ok": 1, "handle": 2, "loop": None}, None)
    board2 = Userdata({"loop": loop})
    second = Recorder(SQLiteStore(str(tmp_path / "two.db")), board2, "bot", frozenset({"DONE"}))
    second(started("r2"))
    second(step(1, "A", "B"))
    second.close()
    assert checkpoints(tmp_path / "two.db")[-1] == (1, [["B"]], {}, ["loop"])


def test_the_stored_checkpoint_is_the_newest_steps_and_a_stop_has_none(tmp_path):
    board = Userdata({"n": 0})
    store = Gated(str(tmp_path / "runs.db"))
    recorder = Recorder(store, board, "bot", frozenset({"DONE"}))
    recorder(started())
    for seq in range(1, 6):
        board["n"] = seq
        recorder(step(seq, "A" if seq % 2 else "B", "B" if seq % 2 else "A"))
    board["n"] = 99
    recorder(step(6, "B", "DONE"))  # into an outcome: no checkpoint
    store.gate.set()  # the first batch is the started event alone; the steps come in the batches after it
    recorder.close()
    stored = checkpoints(tmp_path / "runs.db")
    assert stored[0] == (0, [["A"]], {"n": 0}, None) and stored[-1] == (5, [["B"]], {"n": 5}, None)


@pytest.mark.parametrize("text", ['{"a": 1}', '{"a": [1, 2.5, null, true]}', "[1]", "NaN", '"x"', '{"é": "\\u2028"}',
                                  '{"a": 1} {"b": 2}', '{"a": 1}x', '{"a": }', '{"a": "\x01"}', "", "\ufeff{}",
                                  '{"a": 1', "01", '{"a": "\\ud800"}'])
def test_ingest_reads_a_line_as_json_loads_does_errors_included(text):
    from smdl.store.ingest import loads

    try:
        wanted: object = json.loads(text)
    except ValueError as exc:
        wanted = ("error", str(exc))
    try:
        got: object = loads(text)
    except ValueError as exc:
        got = ("error", str(exc))
    assert repr(got) == repr(wanted)  # repr: NaN is not equal to itself


def test_ingest_reads_a_line_nested_too_deeply_as_a_recursion_error():
    from smdl.store.ingest import loads, parse

    with pytest.raises(RecursionError):
        loads("[" * 100_000 + "]" * 100_000)
    assert parse("[" * 100_000 + "]" * 100_000) == "JSON nested too deeply"
