"""The SQLite backend (stdlib ``sqlite3``, WAL mode): the default store, one file."""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from smdl.store.base import Checkpoint, IngestReport, RunRow, Store, StoreError, runs_query
from smdl.store.ingest import one_run, parse_lines, state_of, target_of

SCHEMA_VERSION = 2

# Version 1: the contract's tables (docs/commands/runs.md). Version 2 adds `checkpoints.unsaved`
# (the userdata keys a partial checkpoint could not hold, a JSON list).
SCHEMA_V1 = """
CREATE TABLE runs(
  run_id TEXT PRIMARY KEY, robot TEXT NOT NULL, sm_id TEXT NOT NULL, spec_sha256 TEXT,
  spec_path TEXT, started DOUBLE PRECISION NOT NULL, finished DOUBLE PRECISION,
  result TEXT, outcome TEXT, state TEXT,
  resumed_from TEXT REFERENCES runs(run_id), last_seq INTEGER NOT NULL DEFAULT 0,
  started_event TEXT NOT NULL);
CREATE TABLE events(
  run_id TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE, seq INTEGER NOT NULL,
  stamp DOUBLE PRECISION NOT NULL, event TEXT NOT NULL, state TEXT, body TEXT NOT NULL,
  PRIMARY KEY (run_id, seq));
CREATE TABLE checkpoints(
  run_id TEXT NOT NULL REFERENCES runs(run_id) ON DELETE CASCADE, seq INTEGER NOT NULL,
  path TEXT NOT NULL, userdata TEXT NOT NULL,
  PRIMARY KEY (run_id, seq));
CREATE INDEX runs_by_robot ON runs(robot, started DESC);
CREATE INDEX runs_by_machine ON runs(sm_id, started DESC);
CREATE TABLE smdl_schema(version INTEGER NOT NULL);
"""

MIGRATIONS = {  # version -> the statements that take a store from the version before to it
    2: ["ALTER TABLE checkpoints ADD COLUMN unsaved TEXT"],
}

INSERT_EVENTS = "INSERT OR IGNORE INTO events(run_id, seq, stamp, event, state, body) VALUES "


def _variables() -> int:
    """How many ``?`` a statement may hold: 999 in SQLite before 3.32, 32766 since (a build may set fewer;
    Python 3.11's ``getlimit`` tells)."""
    try:
        probe = sqlite3.connect(":memory:")
        try:
            return int(probe.getlimit(sqlite3.SQLITE_LIMIT_VARIABLE_NUMBER))  # type: ignore[attr-defined]
        finally:
            probe.close()
    except (AttributeError, sqlite3.Error):
        return 32766 if sqlite3.sqlite_version_info >= (3, 32, 0) else 999


VARIABLES = _variables()
ROWS_PER_STATEMENT = 128  # 768 variables: under the 999 that SQLite before 3.32 allows in a statement
# One statement per size (a power of two), each prepared once and kept by sqlite3's statement cache
_INSERTS = {size: INSERT_EVENTS + ", ".join(["(?, ?, ?, ?, ?, ?)"] * size)
            for size in (1 << power for power in range(ROWS_PER_STATEMENT.bit_length()))}

# A live run's rows: the run once (?1), then five values a row, in statements of up to LIVE_ROWS rows
# whose sizes are powers of two, the last one filled up with copies of its last row (which OR IGNORE
# leaves out: the row is stored just before them). Each statement is one step of SQLite with the
# interpreter lock released, after which the writer thread waits to get it back from the run's thread
# (up to a switch interval, 5 ms, while the run holds it, more on a busy machine): fewer, larger
# statements let the writer keep up without taking turns from the run. (A larger size costs more to
# prepare, once: 1,024 rows about 4 ms; and a NULL costs sqlite3 a search for an adapter, so the
# padding is not rows of NULLs.)
LIVE_ROWS = 1024 if VARIABLES >= 5 * 1024 + 1 else 128
_LIVE_INSERTS = {size: INSERT_EVENTS + ", ".join(["(?1, ?, ?, ?, ?, ?)"] * size)
                 for size in (1 << power for power in range(LIVE_ROWS.bit_length()))}


def insert_rows(db: sqlite3.Connection, run_id: str, columns: Sequence[Sequence[Any]]) -> None:
    """Insert a live run's ``events`` rows given as their columns ``(seqs, stamps, events, states, bodies)``
    (its run is ``run_id``) in as few statements as the sizes of :data:`_LIVE_INSERTS` allow."""
    count = len(columns[0])
    first = 0
    while first < count:
        left = count - first
        size = LIVE_ROWS if left >= LIVE_ROWS else 1 << (left - 1).bit_length()
        end = first + min(size, left)
        values: list[Any] = [run_id] * (5 * size + 1)
        for at, column in enumerate(columns, 1):  # a row's five values after the run, column by column
            values[at:5 * (end - first) + 1:5] = column[first:end]
            if size > left:  # filled up with the last row again
                values[at + 5 * left::5] = [column[-1]] * (size - left)
        db.execute(_LIVE_INSERTS[size], values)
        first = end


def insert_events(db: sqlite3.Connection, values: list[Any]) -> None:
    """Insert ``events`` rows given as one flat list (six values a row) with multi-row statements
    of up to :data:`ROWS_PER_STATEMENT` rows: ``executemany`` steps (and releases the interpreter
    lock for) every row, which cost a live run's writer thread about 40% more CPU than this."""
    count = len(values) // 6
    first = 0
    while first < count:
        left = count - first
        size = ROWS_PER_STATEMENT if left >= ROWS_PER_STATEMENT else 1 << (left.bit_length() - 1)
        db.execute(_INSERTS[size], values[first * 6:(first + size) * 6])
        first += size


RUN_COLUMNS = ("run_id, robot, sm_id, spec_sha256, spec_path, started, finished, result, outcome, state, "
               "resumed_from, last_seq, started_event")


def _problem(path: str, exc: BaseException) -> StoreError:
    text = str(exc) or type(exc).__name__
    if isinstance(exc, sqlite3.DatabaseError) and "not a database" in text:
        return StoreError(f"store {path!r} is not a SQLite database (a damaged or foreign file)")
    if isinstance(exc, sqlite3.OperationalError) and "locked" in text:
        return StoreError(f"store {path!r} is locked by another process ({text})")
    return StoreError(f"store {path!r}: {text}")


class SQLiteStore(Store):
    """A store in one SQLite file, created (with its folder) on first use."""

    kind = "sqlite"

    def __init__(self, path: str, timeout_s: float = 5.0) -> None:
        self.path = path
        try:
            folder = os.path.dirname(os.path.abspath(path))
            os.makedirs(folder, exist_ok=True)
            # one thread at a time: a recorder opens it in the run's thread and writes from its own
            self.db = sqlite3.connect(path, timeout=timeout_s, isolation_level=None, check_same_thread=False)
        except (OSError, sqlite3.Error) as exc:
            raise StoreError(f"cannot open store {path!r}: {getattr(exc, 'strerror', None) or exc}") from None
        try:
            self._prepare()
        except sqlite3.Error as exc:
            self.db.close()
            raise _problem(path, exc) from None
        except StoreError:
            self.db.close()
            raise

    # -- schema -----------------------------------------------------------------------------

    def _prepare(self) -> None:
        db = self.db
        db.execute("PRAGMA foreign_keys=ON")
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not tables:
            try:
                db.executescript("BEGIN IMMEDIATE;" + SCHEMA_V1 + "INSERT INTO smdl_schema VALUES (1);")
                self._migrate(1)
            except sqlite3.OperationalError as exc:
                self._rollback()
                if "already exists" not in str(exc):
                    raise
                self._prepare()  # another process created it first: use theirs
            return
        if "smdl_schema" not in tables or "runs" not in tables:
            raise StoreError(f"store {self.path!r} is a SQLite database but not a smdl run store "
                             f"(its tables: {', '.join(sorted(tables))})")
        rows = db.execute("SELECT version FROM smdl_schema").fetchall()
        if len(rows) != 1 or type(rows[0][0]) is not int:
            raise StoreError(f"store {self.path!r} has a damaged schema version table")
        version = rows[0][0]
        if version > SCHEMA_VERSION:
            raise StoreError(f"store {self.path!r} has schema version {version}, written by a newer smdl; this "
                             f"smdl knows versions up to {SCHEMA_VERSION}: upgrade smdl to use it")
        if version < SCHEMA_VERSION:
            db.execute("BEGIN IMMEDIATE")
            try:
                self._migrate(version)
            except BaseException:
                if db.in_transaction:
                    db.execute("ROLLBACK")
                raise

    def _migrate(self, version: int) -> None:
        """Bring a store at ``version`` to :data:`SCHEMA_VERSION` (inside an open transaction)."""
        db = self.db
        if not db.in_transaction:
            db.execute("BEGIN IMMEDIATE")
        for step in range(version + 1, SCHEMA_VERSION + 1):
            for statement in MIGRATIONS[step]:
                db.execute(statement)
        db.execute("UPDATE smdl_schema SET version = ?", (SCHEMA_VERSION,))
        db.execute("COMMIT")

    def version(self) -> int:
        return int(self.db.execute("SELECT version FROM smdl_schema").fetchone()[0])

    # -- writing ----------------------------------------------------------------------------

    def ingest(self, lines: Iterable[str | bytes], robot: str, run_id: str | None = None) -> IngestReport:
        report = IngestReport()
        current: str | None = run_id  # the run of the last `started` line (before any: the given run)
        runs: dict[str, list[tuple[int, dict[str, Any], str]]] = {}  # each run's lines, in the order they came
        taken, report.rejected = parse_lines(lines)
        owner = one_run(taken, run_id)
        if owner is not None:  # the common batch, a sender's: the lines of one run
            runs[owner] = taken
            taken = []
        for item in taken:
            event = item[1]
            owner = event.get("run_id") or current
            if event["event"] == "started":
                current = owner
            if owner is None:
                report.rejected.append((item[0], "no `run_id` and no `started` event before it"))
                continue
            items = runs.get(owner)
            if items is None:
                runs[owner] = [item]
            else:
                items.append(item)
        db = self.db
        try:
            db.execute("BEGIN IMMEDIATE")
            for owner, items in runs.items():
                self._run_lines(owner, items, robot, report)
            db.execute("COMMIT")
        except sqlite3.Error as exc:
            if db.in_transaction:
                db.execute("ROLLBACK")
            raise _problem(self.path, exc) from None
        report.rejected.sort()
        return report

    def _stored_bodies(self, run_id: str, items: list[tuple[int, dict[str, Any], str]]) -> dict[int, Any]:
        """The stored bodies of the seqs of ``items`` of a run; none looked up past its newest stored seq."""
        found: dict[int, Any] = {}
        newest = self.db.execute("SELECT MAX(seq) FROM events WHERE run_id = ?", (run_id,)).fetchone()[0]
        if newest is None:
            return found
        # a batch that goes on from the stored events asks nothing
        seqs = sorted({seq for seq in (item[1]["seq"] for item in items) if seq <= newest})
        for first in range(0, len(seqs), 500):
            chunk = seqs[first:first + 500]
            marks = ", ".join("?" * len(chunk))
            found.update(self.db.execute(f"SELECT seq, body FROM events WHERE run_id = ? AND seq IN ({marks})",
                                         (run_id, *chunk)).fetchall())
        return found

    def _run_lines(self, run_id: str, items: list[tuple[int, dict[str, Any], str]], robot: str,
                   report: IngestReport) -> None:
        """Store one run's lines of an ingest with a few statements per run, not per line. The outcome is
        the same as one line at a time: the runs row follows the newest `started`, transition and
        `finished` stored, and a seq seen again (stored before, or earlier in the same lines) keeps its
        first body."""
        db = self.db
        row = db.execute("SELECT robot FROM runs WHERE run_id = ?", (run_id,)).fetchone()
        stored = self._stored_bodies(run_id, items) if row else {}
        if row is None:
            _, first, first_body = items[0]
            self._new_run(run_id, first, first_body, robot)
        elif row[0] != robot:  # the same event again writes nothing; anything new is refused
            for number, event, body in items:
                if event["seq"] in stored and _same(stored[event["seq"]], body):
                    report.duplicates += 1
                else:
                    report.rejected.append((number, f"run {run_id} belongs to robot {row[0]!r}, not {robot!r}"))
            return
        new: list[tuple[int, dict[str, Any], str]] = []  # the lines to store, as they came
        if not stored:  # nothing of these lines is stored: the new ones are all but a seq seen again in them
            seqs = [item[1]["seq"] for item in items]
            if len(set(seqs)) == len(seqs):
                new, items = items, []
        keep = new.append
        for item in items:
            seq = item[1]["seq"]
            if seq in stored:
                if _same(stored[seq], item[2]):
                    report.duplicates += 1
                else:
                    report.conflicts += 1
                continue
            stored[seq] = item[2]
            keep(item)
        if not new:
            return
        if items:
            seqs = [item[1]["seq"] for item in new]
        # the newest stored transition: the index read backwards from the run's newest seq, not the whole run
        row = db.execute("SELECT seq FROM events WHERE run_id = ? AND event = 'transition' ORDER BY seq DESC LIMIT 1",
                         (run_id,)).fetchone()
        top = row[0] if row is not None else None
        values: list[Any] = []
        add = values.extend
        for _, e, body in new:
            state = e.get("state")
            if "path" in e or not (state is None or type(state) is str):
                state = state_of(e)
            add((run_id, e["seq"], e["stamp"], e["event"], state, body))
        insert_events(db, values)
        report.stored += len(new)
        report.keys.setdefault(run_id, []).extend(seqs)
        db.execute("UPDATE runs SET last_seq = MAX(last_seq, ?) WHERE run_id = ?", (max(seqs), run_id))
        # The runs row as line after line would leave it: a transition newer than every one stored before it
        # moves `state` (of the consecutive ones only the last counts), `started` and `finished` in turn.
        moves: list[dict[str, Any]] = []  # the transitions that moved `state` since the last started/finished
        for _, event, body in new:
            kind = event["event"]
            if kind == "transition":
                if top is None or event["seq"] > top:
                    top = event["seq"]
                    moves.append(event)
            elif kind in ("started", "finished"):
                self._move(run_id, moves)
                moves = []
                self._update_run(run_id, event, body, ordered=True)
        self._move(run_id, moves)

    def _move(self, run_id: str, moves: list[dict[str, Any]]) -> None:
        """``state`` after these transitions in turn: where the last that names a state leads."""
        for event in reversed(moves):
            state = target_of(event) or state_of(event)
            if state is not None:
                self._set_state(run_id, state)
                return

    def _set_state(self, run_id: str, state: str) -> None:
        self.db.execute("UPDATE runs SET state = ? WHERE run_id = ? AND finished IS NULL", (state, run_id))

    def _new_run(self, run_id: str, event: dict[str, Any], body: str, robot: str, spec_sha256: str | None = None,
                 spec_path: str | None = None, resumed_from: str | None = None) -> None:
        started = event["event"] == "started"
        sm_id = event.get("sm_id") if isinstance(event.get("sm_id"), str) else ""
        self.db.execute(
            f"INSERT INTO runs({RUN_COLUMNS}) VALUES (?, ?, ?, ?, ?, ?, NULL, NULL, NULL, ?, ?, ?, ?)",
            (run_id, robot, sm_id, spec_sha256, spec_path, event["stamp"],
             event.get("initial") if started and isinstance(event.get("initial"), str) else None,
             resumed_from, event["seq"], body if started else "{}"))

    def _update_run(self, run_id: str, event: dict[str, Any], body: str, ordered: bool = False) -> None:
        db = self.db
        kind, seq = event["event"], event["seq"]
        db.execute("UPDATE runs SET last_seq = MAX(last_seq, ?) WHERE run_id = ?", (seq, run_id))
        if kind == "started":
            initial = event.get("initial") if isinstance(event.get("initial"), str) else None
            db.execute("UPDATE runs SET sm_id = ?, started = ?, started_event = ?, "
                       "state = COALESCE(state, ?) WHERE run_id = ?",
                       (event["sm_id"], event["stamp"], body, initial, run_id))
        elif kind == "transition":
            target = target_of(event) or state_of(event)
            newer = 0 if ordered else db.execute("SELECT COUNT(*) FROM events WHERE run_id = ? AND seq > ? AND event = 'transition'",
                               (run_id, seq)).fetchone()[0]
            if not newer and target is not None:
                db.execute("UPDATE runs SET state = ? WHERE run_id = ? AND finished IS NULL", (target, run_id))
        elif kind == "finished":
            outcome = event.get("outcome") if isinstance(event.get("outcome"), str) else None
            result = event.get("result") if isinstance(event.get("result"), str) else None
            db.execute("UPDATE runs SET finished = ?, result = ?, outcome = ?, state = COALESCE(?, state), "
                       "sm_id = CASE WHEN sm_id = '' THEN ? ELSE sm_id END WHERE run_id = ?",
                       (event["stamp"], result, outcome, state_of(event), event["sm_id"], run_id))

    def begin_run(self, event: dict[str, Any], body: str, robot: str, spec_sha256: str | None,
                  spec_path: str | None, resumed_from: str | None) -> None:
        """Store a run's ``started`` event with what only the run knows (its spec, where it resumes)."""
        with self._transaction("BEGIN IMMEDIATE") as db:
            self._new_run(event["run_id"], event, body, robot, spec_sha256, spec_path, resumed_from)
            db.execute("INSERT INTO events(run_id, seq, stamp, event, state, body) VALUES (?, ?, ?, ?, ?, ?)",
                       (event["run_id"], event["seq"], event["stamp"], "started", None, body))

    def record(self, run_id: str, events: Sequence[tuple[dict[str, Any], str]],
               checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]] = ()) -> None:
        """Steps of a live run, in order: their events and checkpoints ``(seq, paths, userdata
        JSON, unsaved keys)`` in one transaction, so a checkpoint never points past the events."""
        with self._transaction() as db:
            # one pass over the events (this runs for every event of a live run): their rows, the newest
            # transition and the `finished` events (the runs row follows those only), the highest seq
            values: list[Any] = []
            add = values.extend
            newest: list[tuple[dict[str, Any], str]] = []
            ends: list[tuple[dict[str, Any], str]] = []
            top = -1
            for pair in events:
                e, body = pair
                kind, seq, state = e["event"], e["seq"], e.get("state")
                if "path" in e or not (state is None or type(state) is str):
                    state = state_of(e)
                add((run_id, seq, e["stamp"], kind, state, body))
                if seq > top:
                    top = seq
                if kind == "transition":
                    newest = [pair]
                elif kind == "finished":
                    ends.append(pair)
            insert_events(db, values)
            if events:
                db.execute("UPDATE runs SET last_seq = MAX(last_seq, ?) WHERE run_id = ?", (top, run_id))
            for event, body in newest + ends:  # the runs row follows the newest step only: events come in order
                self._update_run(run_id, event, body, ordered=True)
            self._checkpoint(run_id, checkpoints)

    def record_rows(self, run_id: str, columns: Sequence[Sequence[Any]], moves: Sequence[tuple[dict[str, Any], str]],
                    checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]] = ()) -> None:
        """:meth:`record` of a live run's rows, as columns, as its recorder queues them (see :meth:`Store.record_rows`):
        no work per event in Python, and a batch of steps is four statements and its inserts, each
        of which hands the interpreter lock to the run's thread and waits to get it back."""
        with self._transaction() as db:
            if columns[0]:
                insert_rows(db, run_id, columns)
                top = max(columns[0])
                event, body = moves[0] if len(moves) == 1 else (None, "")
                if event is not None and event["event"] == "transition":  # the common case: one statement
                    db.execute("UPDATE runs SET last_seq = MAX(last_seq, ?), state = CASE WHEN finished IS NULL "
                               "THEN COALESCE(?, state) ELSE state END WHERE run_id = ?",
                               (top, target_of(event) or state_of(event), run_id))
                else:
                    db.execute("UPDATE runs SET last_seq = MAX(last_seq, ?) WHERE run_id = ?", (top, run_id))
                    for event, body in moves:
                        self._update_run(run_id, event, body, ordered=True)
            self._checkpoint(run_id, checkpoints)

    def _checkpoint(self, run_id: str, checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]]) -> None:
        """Only the newest step's checkpoint: the ones before it in this transaction are never seen by a reader."""
        for seq, paths, userdata, unsaved in checkpoints[-1:]:
            self.db.execute("INSERT OR REPLACE INTO checkpoints(run_id, seq, path, userdata, unsaved) "
                            "VALUES (?, ?, ?, ?, ?)",
                            (run_id, seq, json.dumps(paths), userdata, json.dumps(unsaved) if unsaved else None))

    @contextmanager
    def _transaction(self, begin: str = "BEGIN") -> Iterator[sqlite3.Connection]:
        """One transaction: committed when the block ends, rolled back (a StoreError) when SQLite fails."""
        try:
            self.db.execute(begin)
            yield self.db
            self.db.execute("COMMIT")
        except sqlite3.Error as exc:
            self._rollback()
            raise _problem(self.path, exc) from None

    def _rollback(self) -> None:
        try:
            if self.db.in_transaction:
                self.db.execute("ROLLBACK")
        except sqlite3.Error:
            pass

    # -- reading ----------------------------------------------------------------------------

    def _query(self, sql: str, args: Sequence[Any] = ()) -> list[Any]:
        try:
            return self.db.execute(sql, args).fetchall()
        except sqlite3.Error as exc:
            raise _problem(self.path, exc) from None

    def runs(self, robot: str | None = None, sm_id: str | None = None, result: str | None = None,
             since: float | None = None, limit: int | None = None) -> list[RunRow]:
        sql, args = runs_query(RUN_COLUMNS, "?", "started DESC, run_id", robot, sm_id, result, since, limit)
        return [_run_row(self.path, row) for row in self._query(sql, args)]

    def run(self, run_id: str) -> RunRow | None:
        rows = self._query(f"SELECT {RUN_COLUMNS} FROM runs WHERE run_id = ?", (run_id,))
        return _run_row(self.path, rows[0]) if rows else None

    def events(self, run_id: str, after: int = -1) -> list[tuple[int, str]]:
        rows = self._query("SELECT seq, body FROM events WHERE run_id = ? AND seq > ? ORDER BY seq", (run_id, after))
        for seq, body in rows:
            if type(seq) is not int or not isinstance(body, str):
                raise StoreError(f"store {self.path!r}: a damaged row in `events` of run {run_id} "
                                 f"(seq {str(seq)[:40]!r})")
        return rows

    def gaps(self, run_id: str) -> list[tuple[int, int]]:
        rows = self._query("SELECT seq FROM events WHERE run_id = ? ORDER BY seq", (run_id,))
        gaps, expected = [], 0
        for (seq,) in rows:
            if type(seq) is int:
                if seq > expected:
                    gaps.append((expected, seq - 1))
                expected = max(expected, seq + 1)
        return gaps

    def checkpoint(self, run_id: str) -> Checkpoint | None:
        rows = self._query("SELECT seq, path, userdata, unsaved FROM checkpoints WHERE run_id = ? "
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
                    and isinstance(missing, list) and type(seq) is int):
                raise ValueError("unexpected types")
        except (TypeError, ValueError, RecursionError) as exc:
            raise StoreError(f"store {self.path!r}: the checkpoint of run {run_id} at seq {seq} is damaged "
                             f"({exc})") from None
        return Checkpoint(run_id, seq, paths, data, [str(key) for key in missing])

    def prune(self, older_than_days: float | None, keep_runs: int | None, now: float | None = None) -> int:
        now = time.time() if now is None else now
        rows = self._query("SELECT run_id, robot, sm_id, started, finished FROM runs ORDER BY started DESC, run_id")
        kept: dict[tuple[str, str], int] = {}
        doomed = []
        for run_id, robot, sm_id, started, finished in rows:
            rank = kept.get((robot, sm_id), 0)
            kept[(robot, sm_id)] = rank + 1
            if finished is None or (keep_runs is not None and rank < keep_runs):
                continue
            if older_than_days is not None and not (isinstance(started, (int, float))
                                                    and started < now - older_than_days * 86400):
                continue
            doomed.append(run_id)
        with self._transaction("BEGIN IMMEDIATE") as db:
            db.executemany("UPDATE runs SET resumed_from = NULL WHERE resumed_from = ?",
                           [(r,) for r in doomed])
            db.executemany("DELETE FROM runs WHERE run_id = ?", [(r,) for r in doomed])
        return len(doomed)

    def close(self) -> None:
        try:
            self.db.close()
        except sqlite3.Error:
            pass


def _same(first: Any, second: str) -> bool:
    if first == second:
        return True
    try:
        return bool(json.loads(first) == json.loads(second))
    except (TypeError, ValueError, RecursionError):
        return False


def _run_row(path: str, row: Sequence[Any]) -> RunRow:
    try:
        (run_id, robot, sm_id, sha, spec_path, started, finished, result, outcome, state, resumed, last_seq,
         started_event) = row
        texts = (run_id, robot, sm_id)
        if not all(isinstance(t, str) for t in texts) or not isinstance(started, (int, float)) \
                or type(last_seq) is not int:
            raise TypeError("unexpected types")
        optional = (sha, spec_path, result, outcome, state, resumed, started_event)
        if not all(v is None or isinstance(v, str) for v in optional) \
                or not (finished is None or isinstance(finished, (int, float))):
            raise TypeError("unexpected types")
    except (TypeError, ValueError) as exc:
        raise StoreError(f"store {path!r}: a damaged row in `runs` ({exc}: {str(row[0])[:80]!r})") from None
    return RunRow(run_id, robot, sm_id, sha, spec_path, float(started), None if finished is None else float(finished),
                  result, outcome, state, resumed, last_seq, started_event or "{}")
