"""The run store (issue 14): URLs, schema and its versions, idempotent ingest, damaged stores."""

from __future__ import annotations

import json
import sqlite3

import pytest
from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.store import StoreError, default_path, open_store, sqlite_path
from smdl.store.sqlite import SCHEMA_V1, SCHEMA_VERSION


def line(**fields) -> str:
    return json.dumps(fields)


def started(run_id="r1", seq=0, stamp=100.0, sm_id="M", initial="A"):
    return line(event="started", seq=seq, stamp=stamp, run_id=run_id, sm_id=sm_id, initial=initial, transitions=[])


def step(seq, state, target, stamp=None, outcome="ok"):
    return line(event="transition", seq=seq, stamp=stamp if stamp is not None else 100.0 + seq, state=state,
                outcome=outcome, target=target, duration_s=0.1)


def finished(run_id="r1", seq=9, stamp=200.0, result="FINISHED", outcome="DONE", state="B"):
    return line(event="finished", seq=seq, stamp=stamp, run_id=run_id, sm_id="M", state=state, outcome=outcome,
                result=result, duration_s=1.0, message=None, userdata={})


@pytest.fixture
def store(tmp_path):
    with open_store(str(tmp_path / "runs.db")) as opened:
        yield opened


@pytest.fixture
def any_store(store_url):
    """A fresh store on each backend (tests/conftest.py: SQLite, and PostgreSQL marked slow)."""
    with open_store(store_url) as opened:
        yield opened


def execute(store, sql, *args):
    """Rows of a raw SQL statement (``?`` placeholders) on either backend."""
    if store.kind == "sqlite":
        return store.db.execute(sql, args).fetchall()
    cursor = store.conn.execute(sql.replace("?", "%s"), args)
    return cursor.fetchall() if cursor.description else []


# -- URLs --------------------------------------------------------------------------------------

def test_the_default_store_lives_in_the_xdg_data_folder(monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    assert default_path() == str(tmp_path / "data" / "smdl" / "runs.db")
    assert sqlite_path("sqlite:") == default_path()


def test_without_xdg_the_default_is_under_local_share(monkeypatch, tmp_path):
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_path() == str(tmp_path / ".local" / "share" / "smdl" / "runs.db")


@pytest.mark.parametrize(("url", "path"), [
    ("sqlite:///srv/runs.db", "/srv/runs.db"), ("sqlite:rel/runs.db", "rel/runs.db"), ("runs.db", "runs.db"),
    ("/abs/x.sqlite", "/abs/x.sqlite"),
])
def test_sqlite_urls_and_bare_paths_name_a_file(url, path):
    assert sqlite_path(url) == path


@pytest.mark.parametrize("url", ["postgresql://me@host/db", "postgres://host/db"])
def test_postgresql_urls_name_a_database_not_a_file(url):
    with pytest.raises(StoreError, match="names a database, not a file"):
        sqlite_path(url)


@pytest.mark.parametrize(("url", "message"), [("", "empty"), ("mysql://h/db", "no store backend"),
                                              ("sqlite://host/x.db", "three slashes")])
def test_bad_urls_are_refused_clearly(url, message):
    with pytest.raises(StoreError, match=message):
        sqlite_path(url)


def test_the_store_and_its_folder_are_created_on_first_use(tmp_path):
    path = tmp_path / "deep" / "er" / "runs.db"
    with open_store(f"sqlite:///{path}") as store:
        assert store.version() == SCHEMA_VERSION
    assert path.exists()


# -- schema ------------------------------------------------------------------------------------

def test_the_schema_has_the_contract_tables_and_indexes(store):
    names = {row[0] for row in store.db.execute("SELECT name FROM sqlite_master")}
    assert {"runs", "events", "checkpoints", "runs_by_robot", "runs_by_machine", "smdl_schema"} <= names
    columns = [row[1] for row in store.db.execute("PRAGMA table_info(runs)")]
    assert columns == ["run_id", "robot", "sm_id", "spec_sha256", "spec_path", "started", "finished", "result",
                       "outcome", "state", "resumed_from", "last_seq", "started_event"]
    assert [row[1] for row in store.db.execute("PRAGMA table_info(events)")] == [
        "run_id", "seq", "stamp", "event", "state", "body"]
    assert store.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_an_older_store_is_migrated(tmp_path):
    path = tmp_path / "old.db"
    db = sqlite3.connect(path)
    db.executescript(SCHEMA_V1 + "INSERT INTO smdl_schema VALUES (1);")
    db.execute("INSERT INTO runs(run_id, robot, sm_id, started, started_event) VALUES ('old', 'r', 'M', 1, '{}')")
    db.commit()
    db.close()
    with open_store(str(path)) as store:
        assert store.version() == SCHEMA_VERSION
        assert [row.run_id for row in store.runs()] == ["old"]
        assert "unsaved" in [row[1] for row in store.db.execute("PRAGMA table_info(checkpoints)")]


def test_a_newer_store_is_refused(tmp_path):
    path = tmp_path / "new.db"
    open_store(str(path)).close()
    db = sqlite3.connect(path)
    db.execute("UPDATE smdl_schema SET version = 99")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="schema version 99, written by a newer smdl"):
        open_store(str(path))


def test_a_file_that_is_not_a_database_is_refused(tmp_path):
    path = tmp_path / "junk.db"
    path.write_bytes(b"this is not sqlite at all" * 100)
    with pytest.raises(StoreError, match="not a SQLite database"):
        open_store(str(path))


def test_a_foreign_database_is_refused(tmp_path):
    path = tmp_path / "other.db"
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE customers(id)")
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="not a smdl run store"):
        open_store(str(path))


def test_a_damaged_runs_row_is_a_clear_error(store):
    store.ingest([started()], "bot")
    store.db.execute("UPDATE runs SET started = 'yesterday'")
    with pytest.raises(StoreError, match="damaged row in `runs`"):
        store.runs()


def test_a_damaged_checkpoint_is_a_clear_error(store):
    store.ingest([started()], "bot")
    store.db.execute("INSERT INTO checkpoints(run_id, seq, path, userdata) VALUES ('r1', 0, '[[\"A\"]]', '{oops')")
    with pytest.raises(StoreError, match="checkpoint of run r1 at seq 0 is damaged"):
        store.checkpoint("r1")


# -- ingest ------------------------------------------------------------------------------------

def test_ingest_stores_a_run_and_updates_its_row(any_store):
    store = any_store
    report = store.ingest([started(), step(1, "A", "B"), finished(seq=2)], "bot")
    assert (report.stored, report.duplicates, report.conflicts, report.rejected) == (3, 0, 0, [])
    (run,) = store.runs()
    assert (run.run_id, run.robot, run.sm_id, run.started, run.finished) == ("r1", "bot", "M", 100.0, 200.0)
    assert (run.result, run.outcome, run.state, run.last_seq) == ("FINISHED", "DONE", "B", 2)
    assert json.loads(run.started_event)["initial"] == "A"


def test_a_running_run_shows_the_state_it_is_in(any_store):
    store = any_store
    store.ingest([started(), step(1, "A", "B"), step(2, "B", "C")], "bot")
    run = store.run("r1")
    assert (run.state, run.finished, run.result) == ("C", None, None)


def test_ingest_is_idempotent(any_store):
    store = any_store
    lines = [started(), step(1, "A", "B"), finished(seq=2)]
    store.ingest(lines, "bot")
    again = store.ingest(lines, "bot")
    assert (again.stored, again.duplicates, again.conflicts) == (0, 3, 0)
    assert len(store.events("r1")) == 3


def test_a_different_body_for_a_stored_seq_keeps_the_first_and_counts_a_conflict(any_store):
    store = any_store
    store.ingest([started(), step(1, "A", "B")], "bot")
    report = store.ingest([started(), step(1, "A", "Z")], "bot")
    assert (report.duplicates, report.conflicts) == (1, 1)
    assert json.loads(store.events("r1")[1][1])["target"] == "B"


def test_gaps_are_kept_and_a_late_arrival_fills_them(any_store):
    store = any_store
    store.ingest([started(), step(1, "A", "B"), step(4, "B", "C")], "bot")
    assert store.gaps("r1") == [(2, 3)]
    store.ingest([started(), step(2, "B", "A"), step(3, "A", "B")], "bot")
    assert store.gaps("r1") == []
    assert store.run("r1").state == "C"  # the late steps do not move the state back


def test_bad_lines_never_drop_the_good_ones_beside_them(any_store):
    store = any_store
    lines = [started(), "{", "[1]", line(event="transition", seq=-1, stamp=1.0), line(event="x", seq=True, stamp=1),
             line(event="x", seq=5, stamp="now"),
             step(1, "A", "B"), b"\xff\xfe", ""]
    report = store.ingest(lines, "bot")
    assert report.stored == 2
    assert [number for number, _ in report.rejected] == [2, 3, 4, 5, 6, 8]


def test_events_before_any_started_without_run_id_are_rejected(any_store):
    store = any_store
    report = store.ingest([step(1, "A", "B")], "bot")
    assert report.rejected == [(1, "no `run_id` and no `started` event before it")]


def test_a_second_robot_cannot_write_into_a_run(any_store):
    store = any_store
    store.ingest([started()], "bot")
    report = store.ingest([started(), step(1, "A", "B")], "intruder")
    # the same started event again writes nothing (a duplicate whoever sends it); the new step is refused
    assert report.stored == 0 and report.duplicates == 1 and len(report.rejected) == 1
    assert report.rejected[0][0] == 2 and "belongs to robot 'bot'" in report.rejected[0][1]
    assert [seq for seq, _ in store.events(store.runs()[0].run_id)] == [0]


def test_a_second_robot_with_another_body_for_a_stored_seq_is_refused(any_store):
    store = any_store
    store.ingest([started()], "bot")
    other = json.loads(started())
    other["initial"] = "B"
    report = store.ingest([json.dumps(other)], "intruder")
    assert report.stored == 0 and report.duplicates == 0 and len(report.rejected) == 1


def test_runs_are_listed_newest_first_with_filters(any_store):
    store = any_store
    store.ingest([started("a", stamp=10), finished("a", seq=1, result="FAILED", outcome="X")], "bot1")
    store.ingest([started("b", stamp=20, sm_id="N")], "bot2")
    store.ingest([started("c", stamp=30), finished("c", seq=1)], "bot1")
    assert [r.run_id for r in store.runs()] == ["c", "b", "a"]
    assert [r.run_id for r in store.runs(robot="bot1")] == ["c", "a"]
    assert [r.run_id for r in store.runs(sm_id="N")] == ["b"]
    assert [r.run_id for r in store.runs(result="FAILED")] == ["a"]
    assert [r.run_id for r in store.runs(since=15)] == ["c", "b"]
    assert [r.run_id for r in store.runs(limit=1)] == ["c"]


def test_prune_deletes_old_finished_runs_but_keeps_the_newest_k_and_unfinished(any_store):
    store = any_store
    day = 86400.0
    for index in range(5):
        store.ingest([started(f"r{index}", stamp=index * day), finished(f"r{index}", seq=1, stamp=index * day + 1)],
                     "bot")
    store.ingest([started("live", stamp=0.0)], "bot")
    deleted = store.prune(older_than_days=2, keep_runs=1, now=5 * day)
    assert deleted == 3  # r0, r1, r2 are older than 2 days; r4 is the newest kept; r3 is not old enough
    assert sorted(r.run_id for r in store.runs()) == ["live", "r3", "r4"]
    assert store.events("r0") == []


line_text = st.one_of(
    st.text(max_size=60),
    st.builds(json.dumps, st.dictionaries(st.sampled_from(["event", "seq", "stamp", "run_id", "state", "sm_id",
                                                           "target", "path"]),
                                          st.one_of(st.none(), st.booleans(), st.integers(-3, 2**70),
                                                    st.floats(allow_nan=False), st.text(max_size=300),
                                                    st.lists(st.text(max_size=5), max_size=3)))),
    st.binary(max_size=40),
)


@settings(max_examples=examples(150), deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(line_text, max_size=12))
def test_hostile_lines_never_raise_and_every_good_line_is_kept(store_url, lines):
    good = [started("h"), step(1, "A", "B")]
    mixed = [good[0], *lines, good[1]] if lines else good
    with open_store(store_url) as store:
        execute(store, "DELETE FROM runs")
        report = store.ingest(mixed, "bot")
        # every line that is not blank lands in exactly one count, and the good lines are never rejected
        lines = [text for text in mixed if text.strip()]
        assert report.stored + report.duplicates + report.conflicts + len(report.rejected) == len(lines)
        rejected = {number for number, _ in report.rejected}
        assert 1 not in rejected and len(mixed) not in rejected
        assert 0 in {seq for seq, _ in store.events("h")}
        assert all(isinstance(reason, str) and reason for _, reason in report.rejected)


def test_a_damaged_events_row_is_a_clear_error(store):
    store.ingest([started()], "bot")
    store.db.execute("PRAGMA foreign_keys=OFF")
    store.db.execute("INSERT INTO events(run_id, seq, stamp, event, body) VALUES ('r1', 'one', 1, 'x', '{}')")
    with pytest.raises(StoreError, match="damaged row in `events` of run r1"):
        store.events("r1")


def test_events_before_their_started_event_make_a_row_the_started_event_completes(any_store):
    store = any_store
    report = store.ingest([line(event="transition", seq=3, stamp=5.0, run_id="late", state="A", target="B",
                                outcome="ok")], "bot")
    assert report.stored == 1
    assert (store.run("late").sm_id, store.run("late").state) == ("", "B")
    store.ingest([started("late", stamp=1.0)], "bot")
    run = store.run("late")
    assert (run.sm_id, run.started, run.state, run.last_seq) == ("M", 1.0, "B", 3)
    assert json.loads(run.started_event)["event"] == "started"
    assert store.gaps("late") == [(1, 2)]


def test_a_very_long_path_is_cut_in_the_state_column_and_kept_whole_in_the_body(any_store):
    store = any_store
    long = ["X" * 200] * 50
    store.ingest([started(), line(event="transition", seq=1, stamp=1.0, state="X" * 200, path=long, target="Y",
                                  outcome="ok")], "bot")
    ((state,),) = execute(store, "SELECT state FROM events WHERE seq = 1")
    assert len(state) == 4096
    assert json.loads(store.events("r1")[1][1])["path"] == long
