"""The PostgreSQL backend (psycopg 3, no ORM): one history for a fleet, several monitors on one database.

The tables are SQLite's (docs/commands/runs.md) in PostgreSQL's types: ``events.body`` is
``JSONB`` and ``seq``/``last_seq`` are ``BIGINT`` (SQLite's INTEGER is 64 bits already). Every
transaction that stores events also sends ``NOTIFY smdl_events`` naming the run and the seqs it
stored, so another process attached to the same database (a second ``smdl monitor``) learns of
events it did not store itself: :meth:`PostgresStore.subscribe`.

JSONB keeps the event, not its spelling: ``events()`` answers the stored object as PostgreSQL
writes it (keys in its own order). It cannot hold a NUL character, a lone UTF-16 surrogate, NaN
or Infinity: such lines are refused with that reason (SQLite keeps them).
"""

from __future__ import annotations

import json
import math
import re
import select
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from smdl.store.base import Checkpoint, IngestReport, RunRow, Store, StoreError, Subscription, runs_query
from smdl.store.ingest import parse_lines, state_of, target_of

try:
    import psycopg
    from psycopg import errors as pg_errors
except ImportError:  # pragma: no cover - the message is tested with the module hidden
    psycopg = None  # type: ignore[assignment]

SCHEMA_VERSION = 2  # the same versions as the SQLite backend (smdl/store/sqlite.py)
CHANNEL = "smdl_events"
SCHEMA_LOCK = 0x736D646C  # the advisory lock taken while a store's tables are created or migrated
PAYLOAD_MAX = 7000  # bytes of one NOTIFY payload (PostgreSQL's limit is 8000)
RETRIES = 5  # an ingest that meets a deadlock with another writer is tried again this often

SCHEMA_V1 = [
    """CREATE TABLE runs(
  run_id TEXT PRIMARY KEY, robot TEXT NOT NULL, sm_id TEXT NOT NULL, spec_sha256 TEXT,
  spec_path TEXT, started DOUBLE PRECISION NOT NULL, finished DOUBLE PRECISION,
  result TEXT, outcome TEXT, state TEXT,
  resumed_from TEXT REFERENCES runs(run_id), last_seq BIGINT NOT NULL DEFAULT 0,
  started_event TEXT NOT NULL)""",
    """CREATE TABLE events(
  run_id TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE, seq BIGINT NOT NULL,
  stamp DOUBLE PRECISION NOT NULL, event TEXT NOT NULL, state TEXT, body JSONB NOT NULL,
  PRIMARY KEY (run_id, seq))""",
    """CREATE TABLE checkpoints(
  run_id TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE, seq BIGINT NOT NULL,
  path TEXT NOT NULL, userdata TEXT NOT NULL,
  PRIMARY KEY (run_id, seq))""",
    "CREATE INDEX runs_by_robot ON runs(robot, started DESC)",
    "CREATE INDEX runs_by_machine ON runs(sm_id, started DESC)",
    "CREATE TABLE smdl_schema(version INTEGER NOT NULL)",
]

MIGRATIONS = {  # version -> the statements that take a store from the version before to it
    2: ["ALTER TABLE checkpoints ADD COLUMN unsaved TEXT"],
}

RUN_COLUMNS = ("run_id, robot, sm_id, spec_sha256, spec_path, started, finished, result, outcome, state, "
               "resumed_from, last_seq, started_event")
NEW_RUN = (f"INSERT INTO runs({RUN_COLUMNS}) VALUES (%s, %s, %s, %s, %s, %s, NULL, NULL, NULL, %s, %s, %s, %s) "
           "ON CONFLICT (run_id) DO NOTHING")
INSERT_EVENTS = ("INSERT INTO events(run_id, seq, stamp, event, state, body) "
                 "SELECT r, s, t, e, st, b::jsonb FROM unnest(%b::text[], %b::bigint[], %b::float8[], %b::text[], "
                 "%b::text[], %b::text[]) WITH ORDINALITY AS u(r, s, t, e, st, b, i) ORDER BY i "
                 "ON CONFLICT (run_id, seq) DO NOTHING RETURNING run_id, seq")
# what the runs row of each run is before a batch (locked: the batch's update is computed from it)
BEFORE = ("SELECT run_id, robot, sm_id, started, started_event, state, finished, result, outcome, last_seq, "
          "(SELECT max(seq) FROM events e WHERE e.run_id = runs.run_id AND e.event = 'transition') "
          "FROM runs WHERE run_id = ANY(%s) ORDER BY run_id FOR UPDATE")
UPDATE_RUN = ("UPDATE runs SET sm_id = %s, started = %s, started_event = %s, state = %s, finished = %s, result = %s, "
              "outcome = %s, last_seq = %s WHERE run_id = %s")

_NUL_ESCAPE = re.compile(r"(?<!\\)(?:\\\\)*\\u0000")
_SURROGATE = re.compile("[\ud800-\udfff]")


def available() -> bool:
    """Whether psycopg, which this backend needs, is installed."""
    return psycopg is not None


def shown(url: str) -> str:
    """``url`` with its password, if any, replaced by ``***`` (for messages)."""
    url = re.sub(r"(://[^/@:]*):[^/@]*@", r"\1:***@", url)
    return re.sub(r"(password=)[^&\s]*", r"\1***", url)


def _message(exc: BaseException) -> str:
    text = (str(exc) or type(exc).__name__).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _bad_text(value: Any) -> str | None:
    """Why PostgreSQL cannot store a text inside ``value``: a NUL or a lone surrogate; else None."""
    if isinstance(value, str):
        if "\x00" in value:
            return "a NUL character (\\u0000), which PostgreSQL cannot store"
        if _SURROGATE.search(value):
            return "a lone UTF-16 surrogate, which PostgreSQL cannot store"
        return None
    if isinstance(value, dict):
        for key, item in value.items():
            why = _bad_text(key) or _bad_text(item)
            if why:
                return why
    elif isinstance(value, list):
        for item in value:
            why = _bad_text(item)
            if why:
                return why
    return None


def _refusal(event: dict[str, Any], body: str) -> str | None:
    """Why a line that parse() took cannot go into PostgreSQL's JSONB and TEXT columns, or None."""
    if "\\u" in body or "\x00" in body:
        why = _bad_text(event)
        if why:
            return why
    if ("NaN" in body or "Infinity" in body) and not _finite(event):
        return "NaN or Infinity, which PostgreSQL's JSONB cannot store"
    return None


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(item) for item in value.values())
    if isinstance(value, list):
        return all(_finite(item) for item in value)
    return True


def _ranges(seqs: Iterable[int]) -> list[list[int]]:
    """Sorted seqs as ``[first, last]`` runs of consecutive numbers."""
    ranges: list[list[int]] = []
    for seq in sorted(set(seqs)):
        if ranges and ranges[-1][1] == seq - 1:
            ranges[-1][1] = seq
        else:
            ranges.append([seq, seq])
    return ranges


def payloads(run_id: str, seqs: Iterable[int]) -> list[str]:
    """The NOTIFY payloads announcing ``seqs`` of a run: JSON ``{"run_id", "ranges"}``, each small enough."""
    out: list[str] = []
    chunk: list[list[int]] = []
    size = len(json.dumps(run_id)) + 30
    for pair in _ranges(seqs):
        cost = len(json.dumps(pair)) + 2  # ", " before it
        if chunk and size + cost > PAYLOAD_MAX:
            out.append(json.dumps({"run_id": run_id, "ranges": chunk}))
            chunk, size = [], len(json.dumps(run_id)) + 30
        chunk.append(pair)
        size += cost
    if chunk:
        out.append(json.dumps({"run_id": run_id, "ranges": chunk}))
    return out


class PostgresStore(Store):
    """A store in a PostgreSQL database (its current schema), created on first use."""

    kind = "postgresql"

    def __init__(self, url: str, connect_timeout_s: int = 10) -> None:
        if psycopg is None:
            raise StoreError("a PostgreSQL store needs psycopg, which is not installed: "
                             "pip install 'smdl-robot[postgres]'")
        self.url = url
        self.where = shown(url)
        self.connect_timeout_s = connect_timeout_s
        self.conn = self._connect()
        self.pid = self.conn.info.backend_pid  # this store's own NOTIFYs carry it: subscribe() skips them
        try:
            self._prepare()
        except psycopg.Error as exc:
            self.close()
            raise self._problem(exc) from None
        except StoreError:
            self.close()
            raise

    def _connect(self) -> Any:
        try:
            return psycopg.connect(self.url, autocommit=True, connect_timeout=self.connect_timeout_s)
        except (psycopg.Error, ValueError) as exc:  # ValueError: psycopg's own check of the URL
            raise StoreError(f"cannot connect to the PostgreSQL store {self.where}: {_message(exc)}") from None

    def _live(self) -> Any:
        """The connection; a new one when the last was lost (a restarted server, a dropped link)."""
        if self.conn.broken:
            self.conn = self._connect()
            self.pid = self.conn.info.backend_pid
        return self.conn

    def _problem(self, exc: BaseException) -> StoreError:
        return StoreError(f"store {self.where}: {_message(exc)}")

    # -- schema -----------------------------------------------------------------------------

    def _prepare(self) -> None:
        with self.conn.transaction():
            self.conn.execute("SELECT pg_advisory_xact_lock(%s)", (SCHEMA_LOCK,))
            present = self.conn.execute("SELECT to_regclass('smdl_schema') IS NOT NULL, "
                                        "to_regclass('runs') IS NOT NULL").fetchone()
            if present == (False, False):
                for statement in SCHEMA_V1:
                    self.conn.execute(statement)
                self.conn.execute("INSERT INTO smdl_schema VALUES (1)")
                self._migrate(1)
                return
            if present != (True, True):
                raise StoreError(f"store {self.where} is a PostgreSQL database but not a smdl run store "
                                 "(it has a `runs` or `smdl_schema` table without the other)")
            rows = self.conn.execute("SELECT version FROM smdl_schema").fetchall()
            if len(rows) != 1 or type(rows[0][0]) is not int:
                raise StoreError(f"store {self.where} has a damaged schema version table")
            version = rows[0][0]
            if version > SCHEMA_VERSION:
                raise StoreError(f"store {self.where} has schema version {version}, written by a newer smdl; this "
                                 f"smdl knows versions up to {SCHEMA_VERSION}: upgrade smdl to use it")
            if version < SCHEMA_VERSION:
                self._migrate(version)

    def _migrate(self, version: int) -> None:
        """Bring a store at ``version`` to :data:`SCHEMA_VERSION` (inside the open transaction)."""
        for step in range(version + 1, SCHEMA_VERSION + 1):
            for statement in MIGRATIONS[step]:
                self.conn.execute(statement)
        self.conn.execute("UPDATE smdl_schema SET version = %s", (SCHEMA_VERSION,))

    def version(self) -> int:
        return int(self._query("SELECT version FROM smdl_schema")[0][0])

    # -- writing ----------------------------------------------------------------------------

    def ingest(self, lines: Iterable[str | bytes], robot: str, run_id: str | None = None) -> IngestReport:
        report = IngestReport()
        accepted: list[tuple[int, str, dict[str, Any], str]] = []  # (line number, run_id, event, body)
        robot_problem = _bad_text(robot) or (_bad_text(run_id) if run_id is not None else None)
        current: str | None = run_id  # the run of the last `started` line (before any: the given run)
        taken, report.rejected = parse_lines(lines)
        for number, event, body in taken:
            owner = event.get("run_id") or current
            if event["event"] == "started":
                current = owner
            if owner is None:
                report.rejected.append((number, "no `run_id` and no `started` event before it"))
                continue
            why = (f"the robot name or run id has {robot_problem}" if robot_problem else None) or _refusal(event, body)
            if why is not None:
                report.rejected.append((number, why))
                continue
            accepted.append((number, owner, event, body))
        if accepted:
            report.add(self._transact(lambda: self._ingest(accepted, robot)))
        report.rejected.sort()
        return report

    def _transact(self, work: Callable[[], Any], again: bool = True) -> Any:
        """``work()`` in one transaction, tried again after a deadlock with another writer and (when
        ``again``) once on a new connection when the connection was lost: a write keyed by
        ``(run_id, seq)`` done twice is done once."""
        reconnected = False
        for attempt in range(RETRIES):
            try:
                with self._live().transaction():
                    return work()
            except (pg_errors.DeadlockDetected, pg_errors.SerializationFailure, pg_errors.UniqueViolation) as exc:
                if attempt == RETRIES - 1:
                    raise self._problem(exc) from None
                time.sleep(0.01 * (attempt + 1))
            except psycopg.OperationalError as exc:
                if not (again and self.conn.broken and not reconnected):
                    raise self._problem(exc) from None
                reconnected = True
            except psycopg.Error as exc:
                raise self._problem(exc) from None
        raise self._problem(RuntimeError("the store kept failing"))

    def _ingest(self, accepted: list[tuple[int, str, dict[str, Any], str]], robot: str) -> IngestReport:
        report = IngestReport()
        cur = self.conn.cursor()
        firsts: dict[str, tuple[dict[str, Any], str]] = {}
        for _, run_id, event, body in accepted:
            firsts.setdefault(run_id, (event, body))
        run_ids = sorted(firsts)  # one order for every writer: rows are locked in it, no deadlock
        cur.executemany(NEW_RUN, [_new_run_row(run_id, *firsts[run_id], robot) for run_id in run_ids])
        before = {row[0]: row for row in cur.execute(BEFORE, (run_ids,)).fetchall()}
        owners = {run_id: row[1] for run_id, row in before.items()}
        mine = [item for item in accepted if owners.get(item[1]) == robot]
        foreign = [item for item in accepted if owners.get(item[1]) != robot]
        # a run another robot owns: the same event again is a duplicate whoever sends it; anything else is refused
        for (number, run_id, _, _), equal in zip(foreign, self._same(cur, [(r, e["seq"], b) for _, r, e, b in foreign]),
                                                 strict=True):
            if equal:
                report.duplicates += 1
            else:
                report.rejected.append((number, f"run {run_id} belongs to robot {owners.get(run_id)!r}, not {robot!r}"))
        if not mine:
            return report
        columns: list[list[Any]] = [[], [], [], [], [], []]
        for _, run_id, event, body in mine:
            for column, value in zip(columns, (run_id, event["seq"], float(event["stamp"]), event["event"],
                                               state_of(event), body), strict=True):
                column.append(value)
        inserted = {(run_id, seq) for run_id, seq in cur.execute(INSERT_EVENTS, columns).fetchall()}
        stored: list[tuple[str, dict[str, Any], str]] = []
        again: list[tuple[str, int, str]] = []
        for _, run_id, event, body in mine:
            key = (run_id, event["seq"])
            if key in inserted:
                inserted.discard(key)  # a second line with the same seq in this batch is seen again
                stored.append((run_id, event, body))
                report.keys.setdefault(run_id, []).append(event["seq"])
            else:
                again.append((run_id, event["seq"], body))
        for equal in self._same(cur, again):
            if equal:
                report.duplicates += 1
            else:
                report.conflicts += 1
        report.stored += len(stored)
        self._update_runs(cur, stored, before)
        return report

    @staticmethod
    def _same(cur: Any, keyed: Sequence[tuple[str, int, str]]) -> list[bool]:
        """For each ``(run_id, seq, body)``: whether the store holds that event with an equal JSON body."""
        if not keyed:
            return []
        rows = cur.execute("SELECT COALESCE(e.body = u.b::jsonb, FALSE) FROM unnest(%b::text[], %b::bigint[], "
                           "%b::text[]) WITH ORDINALITY AS u(r, s, b, i) LEFT JOIN events e "
                           "ON e.run_id = u.r AND e.seq = u.s ORDER BY u.i",
                           [[r for r, _, _ in keyed], [s for _, s, _ in keyed], [b for _, _, b in keyed]]).fetchall()
        return [bool(equal) for (equal,) in rows]

    def _update_runs(self, cur: Any, stored: Sequence[tuple[str, dict[str, Any], str]],
                     before: dict[str, Sequence[Any]]) -> None:
        """Bring the ``runs`` rows up to the events just stored (in line order), as the SQLite store
        does event by event, in one update per run; and announce the events (NOTIFY)."""
        if not stored:
            return
        by_run: dict[str, list[tuple[dict[str, Any], str]]] = {}
        for run_id, event, body in stored:
            by_run.setdefault(run_id, []).append((event, body))
        updates, notes = [], []
        for run_id, pairs in sorted(by_run.items()):
            _, _, sm_id, started, started_event, state, finished, result, outcome, last_seq, newest = before[run_id]
            newest = -1 if newest is None else newest  # the highest seq of a stored transition
            for event, body in pairs:
                kind, seq = event["event"], event["seq"]
                last_seq = max(last_seq, seq)
                if kind == "started":
                    initial = event.get("initial") if isinstance(event.get("initial"), str) else None
                    sm_id, started, started_event = event["sm_id"], float(event["stamp"]), body
                    state = state if state is not None else initial
                elif kind == "transition":
                    target = target_of(event) or state_of(event)
                    if newest <= seq and target is not None and finished is None:  # not behind a later step
                        state = target
                    newest = max(newest, seq)
                elif kind == "finished":
                    finished, result, outcome = float(event["stamp"]), _text(event.get("result")), \
                        _text(event.get("outcome"))
                    named = state_of(event)
                    state = named if named is not None else state
                    sm_id = sm_id or event["sm_id"]
            updates.append((sm_id, started, started_event, state, finished, result, outcome, last_seq, run_id))
            notes += [(CHANNEL, payload) for payload in payloads(run_id, (event["seq"] for event, _ in pairs))]
        cur.executemany(UPDATE_RUN, updates)
        cur.executemany("SELECT pg_notify(%s, %s)", notes)

    def begin_run(self, event: dict[str, Any], body: str, robot: str, spec_sha256: str | None,
                  spec_path: str | None, resumed_from: str | None) -> None:
        """Store a run's ``started`` event with what only the run knows (its spec, where it resumes)."""
        why = _refusal(event, body) or _bad_text(robot)
        if why:
            raise StoreError(f"store {self.where}: the run's `started` event has {why}")
        def work() -> None:
            cur = self.conn.cursor()
            cur.execute(NEW_RUN, _new_run_row(event["run_id"], event, body, robot, spec_sha256, spec_path,
                                              resumed_from))
            if cur.rowcount != 1:
                raise StoreError(f"store {self.where} holds a run {event['run_id']} already")
            cur.execute(INSERT_EVENTS, [[event["run_id"]], [event["seq"]], [float(event["stamp"])], ["started"],
                                        [None], [body]])
            cur.execute("SELECT pg_notify(%s, %s)", (CHANNEL, payloads(event["run_id"], [event["seq"]])[0]))

        self._transact(work, again=False)  # not twice: a lost commit would make the run's start look taken

    def record(self, run_id: str, events: Sequence[tuple[dict[str, Any], str]],
               checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]] = ()) -> None:
        """Steps of a live run, in order: their events and checkpoints ``(seq, paths, userdata
        JSON, unsaved keys)`` in one transaction, so a checkpoint never points past the events."""
        kept = [(event, body) for event, body in events if _refusal(event, body) is None]

        def work() -> None:
            cur = self.conn.cursor()
            if kept:
                before = {row[0]: row for row in cur.execute(BEFORE, ([run_id],)).fetchall()}
                columns = [[run_id] * len(kept), [e["seq"] for e, _ in kept], [float(e["stamp"]) for e, _ in kept],
                           [e["event"] for e, _ in kept], [state_of(e) for e, _ in kept], [b for _, b in kept]]
                inserted = {seq for _, seq in cur.execute(INSERT_EVENTS, columns).fetchall()}
                self._update_runs(cur, [(run_id, e, b) for e, b in kept if e["seq"] in inserted], before)
            for seq, paths, userdata, unsaved in checkpoints[-1:]:  # only the newest step's: no reader sees others
                cur.execute("INSERT INTO checkpoints(run_id, seq, path, userdata, unsaved) "
                            "VALUES (%s, %s, %s, %s, %s) ON CONFLICT (run_id, seq) DO UPDATE SET "
                            "path = EXCLUDED.path, userdata = EXCLUDED.userdata, unsaved = EXCLUDED.unsaved",
                            (run_id, seq, json.dumps(paths), userdata, json.dumps(unsaved) if unsaved else None))

        self._transact(work)

    def record_rows(self, run_id: str, columns: Sequence[Sequence[Any]], moves: Sequence[tuple[dict[str, Any], str]],
                    checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]] = ()) -> None:
        """:meth:`record` of the columns; a body that may hold what PostgreSQL refuses (a NUL, a lone
        surrogate, NaN) is read back into its event, so it is refused as :meth:`record` refuses it."""
        given = {event["seq"]: (event, body) for event, body in moves}
        events = []
        for seq, stamp, kind, state, body in zip(*columns, strict=True):
            pair = given.get(seq)
            if pair is None:
                suspect = "\\u" in body or "\x00" in body or "NaN" in body or "Infinity" in body
                pair = (json.loads(body) if suspect else {"event": kind, "seq": seq, "stamp": stamp, "state": state},
                        body)
            events.append(pair)
        self.record(run_id, events, checkpoints)

    # -- reading ----------------------------------------------------------------------------

    def _query(self, sql: str, args: Sequence[Any] = ()) -> list[Any]:
        for attempt in (1, 2):
            try:
                return self._live().execute(sql, args).fetchall()
            except psycopg.OperationalError as exc:
                if attempt == 2 or not self.conn.broken:  # a lost connection: once more, on a new one
                    raise self._problem(exc) from None
            except psycopg.Error as exc:
                raise self._problem(exc) from None
        raise AssertionError("unreachable")  # pragma: no cover

    def runs(self, robot: str | None = None, sm_id: str | None = None, result: str | None = None,
             since: float | None = None, limit: int | None = None) -> list[RunRow]:
        sql, args = runs_query(RUN_COLUMNS, "%s", 'started DESC, run_id COLLATE "C"', robot, sm_id, result, since, limit)
        return [_run_row(row) for row in self._query(sql, args)]

    def run(self, run_id: str) -> RunRow | None:
        if _bad_text(run_id):
            return None
        rows = self._query(f"SELECT {RUN_COLUMNS} FROM runs WHERE run_id = %s", (run_id,))
        return _run_row(rows[0]) if rows else None

    def events(self, run_id: str, after: int = -1) -> list[tuple[int, str]]:
        if _bad_text(run_id):
            return []
        return [tuple(row) for row in self._query("SELECT seq, body::text FROM events WHERE run_id = %s AND seq > %s "
                                                  "ORDER BY seq", (run_id, after))]

    def gaps(self, run_id: str) -> list[tuple[int, int]]:
        if _bad_text(run_id):
            return []
        rows = self._query("SELECT seq FROM events WHERE run_id = %s ORDER BY seq", (run_id,))
        gaps, expected = [], 0
        for (seq,) in rows:
            if seq > expected:
                gaps.append((expected, seq - 1))
            expected = max(expected, seq + 1)
        return gaps

    def checkpoint(self, run_id: str) -> Checkpoint | None:
        if _bad_text(run_id):
            return None
        rows = self._query("SELECT seq, path, userdata, unsaved FROM checkpoints WHERE run_id = %s "
                           "ORDER BY seq DESC LIMIT 1", (run_id,))
        if not rows:
            return None
        seq, path, userdata, unsaved = rows[0]
        try:
            paths = json.loads(path)
            data = json.loads(userdata)
            missing = json.loads(unsaved) if unsaved is not None else []
            if not (isinstance(paths, list) and all(isinstance(p, list) and all(isinstance(n, str) for n in p)
                                                    for p in paths) and isinstance(data, dict)
                    and isinstance(missing, list)):
                raise ValueError("unexpected types")
        except (TypeError, ValueError, RecursionError) as exc:
            raise StoreError(f"store {self.where}: the checkpoint of run {run_id} at seq {seq} is damaged "
                             f"({exc})") from None
        return Checkpoint(run_id, seq, paths, data, [str(key) for key in missing])

    def prune(self, older_than_days: float | None, keep_runs: int | None, now: float | None = None) -> int:
        now = time.time() if now is None else now
        rows = self._query("SELECT run_id, robot, sm_id, started, finished FROM runs "
                           "ORDER BY started DESC, run_id COLLATE \"C\"")
        kept: dict[tuple[str, str], int] = {}
        doomed = []
        for run_id, robot, sm_id, started, finished in rows:
            rank = kept.get((robot, sm_id), 0)
            kept[(robot, sm_id)] = rank + 1
            if finished is None or (keep_runs is not None and rank < keep_runs):
                continue
            if older_than_days is not None and not started < now - older_than_days * 86400:
                continue
            doomed.append(run_id)
        def work() -> None:
            self.conn.execute("UPDATE runs SET resumed_from = NULL WHERE resumed_from = ANY(%s)", (doomed,))
            self.conn.execute("DELETE FROM runs WHERE run_id = ANY(%s)", (doomed,))

        self._transact(work)
        return len(doomed)

    # -- other processes' events ------------------------------------------------------------

    def subscribe(self, callback: Callable[[str, list[tuple[int, str]]], None]) -> Subscription:
        """Call ``callback(run_id, [(seq, body), ...])`` from a thread of its own for every batch
        of events another connection stores (LISTEN/NOTIFY); this store's own writes are skipped."""
        return _Listener(self, callback)

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:  # noqa: BLE001 -- closing a broken connection must not raise
            pass


class _Listener(Subscription):
    """The thread behind :meth:`PostgresStore.subscribe`: one connection LISTENs, another reads.

    A lost connection (a restarted server, a dropped link) is opened again, waiting a little
    longer after each failure; ``problem`` says why while it is down. NOTIFYs sent meanwhile
    are gone, so once back it delivers what it missed: the events after the last one it
    delivered of every run it has heard of, and every event of the runs that started since
    shortly before the loss (by their `started` stamp).
    """

    POLL_S = 0.25  # how often the thread looks whether it was closed
    BACKOFF_S = (0.2, 5.0)  # the first and the longest wait between attempts to connect again
    SINCE_S = 300.0  # after a loss, runs that started this long before it are looked at too
    REMEMBERED = 10_000  # runs whose last delivered seq is kept (the most recently heard)

    def __init__(self, store: PostgresStore, callback: Callable[[str, list[tuple[int, str]]], None]) -> None:
        self.store = store
        self.callback = callback
        self.stopped = threading.Event()
        self.problem: str | None = None
        self.reconnects = 0
        self.seen: OrderedDict[str, int] = OrderedDict()  # run_id -> the last seq delivered
        self.pending: list[Any] = []
        self.listen: Any = None
        self.read: Any = None
        self._open()  # a store that cannot be reached now is the caller's StoreError
        self.thread = threading.Thread(target=self._loop, name="smdl-store-listener", daemon=True)
        self.thread.start()

    def _open(self) -> None:
        self._drop()
        self.listen = self.store._connect()
        self.read = self.store._connect()
        self.listen.add_notify_handler(self.pending.append)
        self.listen.execute(f"LISTEN {CHANNEL}")

    def _drop(self) -> None:
        for conn in (self.listen, self.read):
            if conn is not None:
                try:
                    conn.close()
                except Exception:  # noqa: BLE001 -- closing a broken connection must not raise
                    pass
        self.listen = self.read = None

    def _loop(self) -> None:
        while not self.stopped.is_set():
            try:
                while not self.stopped.is_set():
                    readable, _, _ = select.select([self.listen.fileno()], [], [], self.POLL_S)
                    if readable:
                        self.listen.execute("SELECT 1")  # takes in the notifications waiting on the socket
                    while self.pending:
                        self._deliver(self.pending.pop(0))
                return
            except Exception as exc:  # noqa: BLE001 -- a lost connection: open it again, below
                if self.stopped.is_set():
                    return
                self.problem = _message(exc)
            lost = time.time()
            wait, longest = self.BACKOFF_S
            while not self.stopped.is_set():
                try:
                    self._open()
                    self.reconnects += 1
                    self._catch_up(lost)
                    self.problem = None
                    break
                except Exception as exc:  # noqa: BLE001 -- still down: try again a little later
                    self.problem = _message(exc)
                    self.stopped.wait(wait)
                    wait = min(longest, wait * 2)

    def _catch_up(self, lost: float) -> None:
        """Deliver the events stored while the connection was down (their NOTIFYs are gone)."""
        rows = self.read.execute("SELECT run_id, last_seq FROM runs WHERE run_id = ANY(%s) OR started >= %s",
                                 (list(self.seen), lost - self.SINCE_S)).fetchall()
        for run_id, last_seq in rows:
            after = self.seen.get(run_id, -1)
            if last_seq > after:
                self._hand(run_id, [tuple(row) for row in self.read.execute(
                    "SELECT seq, body::text FROM events WHERE run_id = %s AND seq > %s ORDER BY seq",
                    (run_id, after)).fetchall()])

    def _deliver(self, note: Any) -> None:
        if note.pid == self.store.pid:
            return
        try:
            payload = json.loads(note.payload)
            run_id = payload["run_id"]
            ranges = [(int(first), int(last)) for first, last in payload["ranges"]]
        except (ValueError, KeyError, TypeError):
            return  # not ours
        events: list[tuple[int, str]] = []
        for first, last in ranges:
            events += [tuple(row) for row in self.read.execute(
                "SELECT seq, body::text FROM events WHERE run_id = %s AND seq BETWEEN %s AND %s ORDER BY seq",
                (run_id, first, last)).fetchall()]
        self._hand(run_id, events)

    def _hand(self, run_id: str, events: list[tuple[int, str]]) -> None:
        if not events:
            return
        self.seen[run_id] = max(self.seen.get(run_id, -1), events[-1][0])
        self.seen.move_to_end(run_id)
        while len(self.seen) > self.REMEMBERED:
            self.seen.popitem(last=False)
        try:
            self.callback(run_id, events)
        except Exception:  # noqa: BLE001 -- a failing callback must not end the subscription
            pass

    def close(self) -> None:
        self.stopped.set()
        self.thread.join(5)
        self._drop()


def _text(value: Any) -> str | None:
    return value if isinstance(value, str) else None


def _new_run_row(run_id: str, event: dict[str, Any], body: str, robot: str, spec_sha256: str | None = None,
                 spec_path: str | None = None, resumed_from: str | None = None) -> tuple[Any, ...]:
    started = event["event"] == "started"
    sm_id = event.get("sm_id") if isinstance(event.get("sm_id"), str) else ""
    initial = event.get("initial") if started and isinstance(event.get("initial"), str) else None
    return (run_id, robot, sm_id, spec_sha256, spec_path, float(event["stamp"]), initial, resumed_from,
            event["seq"], body if started else "{}")


def _run_row(row: Sequence[Any]) -> RunRow:
    (run_id, robot, sm_id, sha, spec_path, started, finished, result, outcome, state, resumed, last_seq,
     started_event) = row
    return RunRow(run_id, robot, sm_id, sha, spec_path, float(started), None if finished is None else float(finished),
                  result, outcome, state, resumed, int(last_seq), started_event or "{}")
