"""The run store on PostgreSQL (issue 14): schema and versions, JSONB, NOTIFY between processes.

The behaviour both backends share is tested once for both in tests/test_store.py (store_url);
these are PostgreSQL's own. A throwaway cluster per session (tests/store_support/postgres.py);
all but the smoke test are marked slow.
"""

from __future__ import annotations

import json
import threading
import time

import pytest

from smdl.store import StoreError, open_store
from smdl.store import postgres as backend

slow = pytest.mark.slow


def line(**fields) -> str:
    return json.dumps(fields)


def started(run_id="r1", seq=0, stamp=100.0, sm_id="M", initial="A"):
    return line(event="started", seq=seq, stamp=stamp, run_id=run_id, sm_id=sm_id, initial=initial, transitions=[])


def step(seq, state, target, run_id="r1", stamp=None):
    return line(event="transition", seq=seq, stamp=stamp if stamp is not None else 100.0 + seq, run_id=run_id,
                state=state, outcome="ok", target=target, duration_s=0.1)


def until(predicate, timeout=20.0):
    """Wait for ``predicate()`` (another process's NOTIFY arrives when it arrives), at most ``timeout``."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.02)
    return True


def sql(url, statement, *args):
    import psycopg

    with psycopg.connect(url, autocommit=True) as conn:
        cursor = conn.execute(statement, args)
        return cursor.fetchall() if cursor.description else []


def test_smoke_a_second_store_on_the_database_hears_what_the_first_stores(postgres_url):
    with open_store(postgres_url) as writer, open_store(postgres_url) as reader:
        assert (writer.kind, writer.version()) == ("postgresql", backend.SCHEMA_VERSION)
        heard: list = []
        subscription = reader.subscribe(lambda run_id, events: heard.append((run_id, events)))
        try:
            report = writer.ingest([started(), step(1, "A", "B"), step(1, "A", "B")], "bot")
            assert (report.stored, report.duplicates, report.conflicts) == (2, 1, 0)
            assert until(lambda: sum(len(events) for _, events in heard) == 2)
            assert [(run_id, [seq for seq, _ in events]) for run_id, events in heard] == [("r1", [0, 1])]
            assert json.loads(heard[0][1][1][1])["target"] == "B"
            assert reader.run("r1").state == "B"
        finally:
            subscription.close()


def test_without_psycopg_the_message_names_the_extra(monkeypatch):
    monkeypatch.setattr(backend, "psycopg", None)
    with pytest.raises(StoreError, match=r"pip install 'smdl-robot\[postgres\]'"):
        open_store("postgresql://me@localhost/db")
    assert not backend.available()


@pytest.mark.parametrize(("url", "hidden"), [
    ("postgresql://me:s3cret@127.0.0.1:1/db", "postgresql://me:***@127.0.0.1:1/db"),
    ("postgres://127.0.0.1:1/db?password=s3cret&sslmode=disable", "postgres://127.0.0.1:1/db?password=***&sslmode=disable"),
])
def test_a_password_is_never_shown(url, hidden):
    assert backend.shown(url) == hidden
    assert "s3cret" not in backend.shown(url)


@slow
def test_a_server_that_cannot_be_reached_is_a_clear_error_without_the_password():
    from store_support.postgres import free_port

    with pytest.raises(StoreError, match="cannot connect to the PostgreSQL store") as caught:
        open_store(f"postgresql://me:s3cret@127.0.0.1:{free_port()}/db")
    assert "s3cret" not in str(caught.value)


# -- schema ------------------------------------------------------------------------------------

@slow
def test_the_schema_has_the_contract_tables_with_jsonb_bodies(postgres_url):
    open_store(postgres_url).close()
    columns = sql(postgres_url, "SELECT table_name, column_name, data_type FROM information_schema.columns "
                                "WHERE table_schema = 'public' ORDER BY table_name, ordinal_position")
    by_table: dict = {}
    for table, column, kind in columns:
        by_table.setdefault(table, []).append((column, kind))
    assert [c for c, _ in by_table["runs"]] == ["run_id", "robot", "sm_id", "spec_sha256", "spec_path", "started",
                                                "finished", "result", "outcome", "state", "resumed_from", "last_seq",
                                                "started_event"]
    assert by_table["events"] == [("run_id", "text"), ("seq", "bigint"), ("stamp", "double precision"),
                                  ("event", "text"), ("state", "text"), ("body", "jsonb")]
    assert [c for c, _ in by_table["checkpoints"]] == ["run_id", "seq", "path", "userdata", "unsaved"]
    indexes = {name for (name,) in sql(postgres_url, "SELECT indexname FROM pg_indexes WHERE schemaname = 'public'")}
    assert {"runs_by_robot", "runs_by_machine"} <= indexes
    assert sql(postgres_url, "SELECT version FROM smdl_schema") == [(backend.SCHEMA_VERSION,)]


@slow
def test_the_versions_are_the_sqlite_backends():
    from smdl.store import sqlite

    assert backend.SCHEMA_VERSION == sqlite.SCHEMA_VERSION
    assert sorted(backend.MIGRATIONS) == sorted(sqlite.MIGRATIONS)


@slow
def test_an_older_store_is_migrated(postgres_url):
    for statement in backend.SCHEMA_V1:
        sql(postgres_url, statement)
    sql(postgres_url, "INSERT INTO smdl_schema VALUES (1)")
    sql(postgres_url, "INSERT INTO runs(run_id, robot, sm_id, started, started_event) VALUES ('old', 'r', 'M', 1, '{}')")
    with open_store(postgres_url) as store:
        assert store.version() == backend.SCHEMA_VERSION
        assert [row.run_id for row in store.runs()] == ["old"]
    names = [c for (c,) in sql(postgres_url, "SELECT column_name FROM information_schema.columns "
                                             "WHERE table_name = 'checkpoints'")]
    assert "unsaved" in names


@slow
def test_a_newer_store_is_refused(postgres_url):
    open_store(postgres_url).close()
    sql(postgres_url, "UPDATE smdl_schema SET version = 99")
    with pytest.raises(StoreError, match="schema version 99, written by a newer smdl"):
        open_store(postgres_url)


@slow
def test_a_foreign_database_is_refused(postgres_url):
    sql(postgres_url, "CREATE TABLE runs(id integer)")
    with pytest.raises(StoreError, match="not a smdl run store"):
        open_store(postgres_url)


@slow
def test_other_tables_of_the_database_are_left_alone(postgres_url):
    sql(postgres_url, "CREATE TABLE customers(id integer)")
    with open_store(postgres_url) as store:
        store.ingest([started()], "bot")
    assert sql(postgres_url, "SELECT count(*) FROM customers") == [(0,)]


@slow
def test_many_processes_opening_a_new_database_at_once_create_it_once(postgres_url):
    problems: list = []

    def opening():
        try:
            open_store(postgres_url).close()
        except StoreError as exc:
            problems.append(exc)

    threads = [threading.Thread(target=opening) for _ in range(6)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert problems == []
    assert sql(postgres_url, "SELECT version FROM smdl_schema") == [(backend.SCHEMA_VERSION,)]


# -- what JSONB and TEXT cannot hold -----------------------------------------------------------

@slow
@pytest.mark.parametrize(("bad", "reason"), [
    ('{"event": "x", "seq": 3, "stamp": 1.0, "note": NaN}', "NaN or Infinity"),
    ('{"event": "x", "seq": 3, "stamp": 1.0, "note": [1, -Infinity]}', "NaN or Infinity"),
    ('{"event": "x", "seq": 3, "stamp": 1.0, "note": "a\\u0000b"}', "NUL character"),
    ('{"event": "x", "seq": 3, "stamp": 1.0, "state": "a\\u0000b"}', "NUL character"),
    ('{"event": "x", "seq": 3, "stamp": 1.0, "note": {"k\\u0000": 1}}', "NUL character"),
    ('{"event": "x", "seq": 3, "stamp": 1.0, "note": "\\ud800"}', "lone UTF-16 surrogate"),
])
def test_lines_postgresql_cannot_hold_are_refused_and_the_good_ones_kept(postgres_url, bad, reason):
    with open_store(postgres_url) as store:
        report = store.ingest([started(), bad, step(1, "A", "B")], "bot")
        assert report.stored == 2
        assert [(number, reason in why) for number, why in report.rejected] == [(2, True)]
        assert [seq for seq, _ in store.events("r1")] == [0, 1]


@slow
def test_escapes_that_are_not_nul_are_kept(postgres_url):
    text = '{"event": "x", "seq": 1, "stamp": 1.0, "note": "\\\\u0000 \\u00e9 \\ud83d\\ude00 NaN Infinity"}'
    with open_store(postgres_url) as store:
        report = store.ingest([started(), text], "bot")
        assert (report.stored, report.rejected) == (2, [])
        assert json.loads(store.events("r1")[1][1])["note"] == "\\u0000 \u00e9 \U0001f600 NaN Infinity"


@slow
def test_bodies_come_back_as_the_same_json(postgres_url):
    lines = [started(), step(1, "A", "B"), line(event="feedback", seq=2, stamp=1.5, run_id="r1", data={"z": 1, "a": 2.5})]
    with open_store(postgres_url) as store:
        store.ingest(lines, "bot")
        assert [json.loads(body) for _, body in store.events("r1")] == [json.loads(text) for text in lines]
        assert [seq for seq, _ in store.events("r1", after=0)] == [1, 2]


@slow
def test_queries_by_a_name_postgresql_cannot_hold_find_nothing(postgres_url):
    with open_store(postgres_url) as store:
        assert (store.run("a\x00b"), store.events("a\x00b"), store.gaps("a\x00b"), store.checkpoint("a\x00b")) == (
            None, [], [], None)


# -- concurrent writers ------------------------------------------------------------------------

@slow
def test_two_stores_ingesting_the_same_events_at_once_store_each_once(postgres_url):
    runs = [f"run{index}" for index in range(8)]
    lines = [text for run_id in runs for text in [started(run_id), *(step(seq, "A", "B", run_id) for seq in range(1, 40))]]
    reports: list = []

    def ingesting(order):
        with open_store(postgres_url) as store:
            for start in range(0, len(order), 25):
                reports.append(store.ingest(order[start:start + 25], "bot"))

    threads = [threading.Thread(target=ingesting, args=(order,)) for order in (lines, lines[::-1], lines)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert sum(report.stored for report in reports) == len(lines)
    assert sum(report.duplicates for report in reports) == 2 * len(lines)
    assert sum(report.conflicts + len(report.rejected) for report in reports) == 0
    with open_store(postgres_url) as store:
        assert all([seq for seq, _ in store.events(run_id)] == list(range(40)) for run_id in runs)
        assert {row.last_seq for row in store.runs()} == {39}


# -- the live run's writes and checkpoints -----------------------------------------------------

@slow
def test_record_stores_events_and_only_the_newest_checkpoint(postgres_url):
    first = json.loads(started())
    with open_store(postgres_url) as store:
        store.begin_run(first, started(), "bot", "abc", "spec.toml", None)
        events = [(json.loads(step(seq, "A", "B")), step(seq, "A", "B")) for seq in (1, 2)]
        store.record("r1", events, [(1, [["B"]], '{"n": 1}', []), (2, [["B"]], '{"n": 2}', ["handle"])])
        checkpoint = store.checkpoint("r1")
        assert (checkpoint.seq, checkpoint.paths, checkpoint.userdata, checkpoint.unsaved) == (2, [["B"]], {"n": 2},
                                                                                               ["handle"])
        row = store.run("r1")
        assert (row.spec_sha256, row.spec_path, row.last_seq, row.state) == ("abc", "spec.toml", 2, "B")
        with pytest.raises(StoreError, match="holds a run r1 already"):
            store.begin_run(first, started(), "bot", None, None, None)
    assert sql(postgres_url, "SELECT count(*) FROM checkpoints") == [(1,)]


@slow
def test_a_damaged_checkpoint_is_a_clear_error(postgres_url):
    with open_store(postgres_url) as store:
        store.ingest([started()], "bot")
        sql(postgres_url, "INSERT INTO checkpoints(run_id, seq, path, userdata) VALUES ('r1', 0, '[[\"A\"]]', '{oops')")
        with pytest.raises(StoreError, match="checkpoint of run r1 at seq 0 is damaged"):
            store.checkpoint("r1")


# -- NOTIFY --------------------------------------------------------------------------------------

@slow
def test_a_store_does_not_hear_its_own_writes_and_close_ends_the_delivery(postgres_url):
    with open_store(postgres_url) as store, open_store(postgres_url) as other:
        heard: list = []
        subscription = store.subscribe(lambda run_id, events: heard.append(run_id))
        store.ingest([started("mine")], "bot")
        other.ingest([started("theirs")], "bot")
        assert until(lambda: "theirs" in heard)
        assert "mine" not in heard
        subscription.close()
        assert not subscription.thread.is_alive()
        other.ingest([started("later")], "bot")
        time.sleep(0.5)
        assert heard == ["theirs"]


@slow
def test_a_failing_callback_does_not_end_the_delivery(postgres_url):
    with open_store(postgres_url) as store, open_store(postgres_url) as other:
        heard: list = []

        def callback(run_id, events):
            heard.append(run_id)
            raise RuntimeError("a bug in the hub")

        subscription = store.subscribe(callback)
        try:
            other.ingest([started("one")], "bot")
            other.ingest([started("two")], "bot")
            assert until(lambda: heard == ["one", "two"])
            assert subscription.problem is None
        finally:
            subscription.close()


@slow
def test_a_big_batch_is_announced_in_payloads_postgresql_takes(postgres_url):
    seqs = list(range(0, 6000, 2))  # no two consecutive: 3,000 ranges, more than one payload holds
    assert len(backend.payloads("r1", seqs)) > 1
    assert all(len(payload.encode()) <= 8000 for payload in backend.payloads("r1", seqs))
    with open_store(postgres_url) as store, open_store(postgres_url) as other:
        heard: list = []
        subscription = store.subscribe(lambda run_id, events: heard.extend(seq for seq, _ in events))
        try:
            other.ingest([started(), *(step(seq, "A", "B") for seq in seqs[1:])], "bot")
            assert until(lambda: len(heard) == len(seqs))
            assert sorted(heard) == seqs
        finally:
            subscription.close()


def test_payload_ranges_cover_exactly_the_seqs():
    payloads = backend.payloads("r", [5, 1, 2, 3, 9, 7, 8, 2])
    assert [json.loads(p) for p in payloads] == [{"run_id": "r", "ranges": [[1, 3], [5, 5], [7, 9]]}]


# -- lost connections --------------------------------------------------------------------------

def terminate(url, pids):
    """Cut these server connections, as a restarted server or a dropped link does."""
    sql(url, "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE pid = ANY(%s)", list(pids))


@slow
def test_a_store_whose_connection_was_lost_connects_again(postgres_url):
    with open_store(postgres_url) as store:
        store.ingest([started()], "bot")
        before = store.pid
        terminate(postgres_url, [before])
        report = store.ingest([step(1, "A", "B")], "bot")  # the lost connection fails; the new one stores
        assert (report.stored, report.rejected) == (1, [])
        assert store.pid != before
        terminate(postgres_url, [store.pid])
        assert [seq for seq, _ in store.events("r1")] == [0, 1]  # a read, too
        terminate(postgres_url, [store.pid])
        assert store.prune(older_than_days=None, keep_runs=None) == 0


@slow
def test_a_listener_whose_connections_were_lost_connects_again_and_misses_nothing(postgres_url):
    with open_store(postgres_url) as store, open_store(postgres_url) as other:
        heard: list = []
        subscription = store.subscribe(lambda run_id, events: heard.extend((run_id, seq) for seq, _ in events))
        try:
            other.ingest([started()], "bot")
            assert until(lambda: ("r1", 0) in heard)
            terminate(postgres_url, [subscription.listen.info.backend_pid, subscription.read.info.backend_pid])
            # stored while the listener is down or coming back: heard by NOTIFY or caught up after it
            other.ingest([step(1, "A", "B"), step(2, "B", "A")], "bot")
            other.ingest([started("new", stamp=time.time())], "bot")  # a run that starts now, by its robot's clock
            assert until(lambda: {("r1", 1), ("r1", 2), ("new", 0)} <= set(heard)), heard
            assert until(lambda: subscription.reconnects == 1 and subscription.problem is None)
            other.ingest([step(3, "A", "B")], "bot")
            assert until(lambda: ("r1", 3) in heard)
        finally:
            subscription.close()
