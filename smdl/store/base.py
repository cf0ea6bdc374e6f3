"""The :class:`Store` interface and the records it answers with."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any


class StoreError(Exception):
    """A store that cannot be opened, read or written: the message says which and why."""


@dataclass
class IngestReport:
    """What an ingest did: events newly stored, seen again (same body), seen again with
    another body (the first kept), and the lines refused as ``(line number, reason)``."""

    stored: int = 0
    duplicates: int = 0
    conflicts: int = 0
    rejected: list[tuple[int, str]] = field(default_factory=list)
    keys: dict[str, list[int]] = field(default_factory=dict)  # the seqs newly stored, per run (for live streams)

    def add(self, other: IngestReport) -> None:
        self.stored += other.stored
        self.duplicates += other.duplicates
        self.conflicts += other.conflicts
        self.rejected.extend(other.rejected)
        for run_id, seqs in other.keys.items():
            self.keys.setdefault(run_id, []).extend(seqs)

    def as_json(self) -> dict[str, Any]:
        return {"stored": self.stored, "duplicates": self.duplicates, "conflicts": self.conflicts,
                "rejected": [{"line": line, "reason": reason} for line, reason in self.rejected]}


@dataclass
class RunRow:
    """One row of ``runs``."""

    run_id: str
    robot: str
    sm_id: str
    spec_sha256: str | None
    spec_path: str | None
    started: float
    finished: float | None
    result: str | None
    outcome: str | None
    state: str | None
    resumed_from: str | None
    last_seq: int
    started_event: str

    def as_json(self) -> dict[str, Any]:
        return {name: getattr(self, name) for name in self.__dataclass_fields__ if name != "started_event"}


@dataclass
class Checkpoint:
    """The newest checkpoint of a run: the active paths about to run, the userdata they are
    entered with, and the userdata keys JSON could not hold (a partial checkpoint)."""

    run_id: str
    seq: int
    paths: list[list[str]]
    userdata: dict[str, Any]
    unsaved: list[str]


class Subscription:
    """What :meth:`Store.subscribe` answers: ``close()`` ends the delivery. This one delivers
    nothing (a backend that cannot hear other processes' writes)."""

    problem: str | None = None  # why the delivery stopped on its own (a lost connection), if it did

    def close(self) -> None:
        """Stop delivering (waits for a delivery under way)."""


class Store(ABC):
    """Runs, events and checkpoints; every backend has this interface (no ORM)."""

    kind = "store"

    @abstractmethod
    def ingest(self, lines: Iterable[str | bytes], robot: str, run_id: str | None = None) -> IngestReport:
        """Store events given as JSON lines (a file, a POST body); never raises for a bad line.

        An event without ``run_id`` belongs to the run of the last ``started`` before it, or
        to ``run_id`` when none came before it (a batch from the middle of a run). An event
        already stored with the same body is a duplicate whoever sends it again; a new event
        for a run another robot owns is refused.
        """

    @abstractmethod
    def begin_run(self, event: dict[str, Any], body: str, robot: str, spec_sha256: str | None,
                  spec_path: str | None, resumed_from: str | None) -> None:
        """Store a live run's ``started`` event with what only the run knows (its spec, where it resumes)."""

    @abstractmethod
    def record(self, run_id: str, events: Sequence[tuple[dict[str, Any], str]],
               checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]] = ()) -> None:
        """Steps of a live run, in order: their events and checkpoints ``(seq, paths, userdata
        JSON, unsaved keys)`` in one transaction, so a checkpoint never points past the events."""

    def record_rows(self, run_id: str, columns: Sequence[Sequence[Any]], moves: Sequence[tuple[dict[str, Any], str]],
                    checkpoints: Sequence[tuple[int, list[list[str]], str, list[str]]] = ()) -> None:
        """:meth:`record` with the events given as the columns of their ``events`` rows, ``(seqs,
        stamps, events, states, bodies)``, in order, as a live run's recorder queues them: ``moves``
        are the ``(event, body)`` of the rows the ``runs`` row follows (the newest transition, then any
        ``finished``), the only ones whose event it keeps. This default gives :meth:`record` the other
        events as their row's fields."""
        given = {event["seq"]: (event, body) for event, body in moves}
        self.record(run_id, [given.get(seq) or ({"event": kind, "seq": seq, "stamp": stamp, "state": state}, body)
                             for seq, stamp, kind, state, body in zip(*columns, strict=True)], checkpoints)

    @abstractmethod
    def runs(self, robot: str | None = None, sm_id: str | None = None, result: str | None = None,
             since: float | None = None, limit: int | None = None) -> list[RunRow]:
        """The runs, newest first."""

    @abstractmethod
    def run(self, run_id: str) -> RunRow | None:
        """One run, or None."""

    @abstractmethod
    def events(self, run_id: str, after: int = -1) -> list[tuple[int, str]]:
        """``(seq, body)`` of a run's stored events after ``after``, in ``seq`` order."""

    @abstractmethod
    def gaps(self, run_id: str) -> list[tuple[int, int]]:
        """The missing ``seq`` ranges ``(first, last)`` between a run's stored events."""

    @abstractmethod
    def checkpoint(self, run_id: str) -> Checkpoint | None:
        """The newest checkpoint of a run, or None."""

    @abstractmethod
    def prune(self, older_than_days: float | None, keep_runs: int | None, now: float | None = None) -> int:
        """Delete finished runs older than the given days, keeping the newest ``keep_runs`` of
        each robot and machine; the number of runs deleted."""

    def subscribe(self, callback: Callable[[str, list[tuple[int, str]]], None]) -> Subscription:
        """Deliver events that *other* processes store, as ``callback(run_id, [(seq, body), ...])``
        from a thread of the store's own, until the answer is closed. PostgreSQL does it with
        LISTEN/NOTIFY; this default (SQLite) delivers nothing: one monitor per SQLite file hears
        every event it stores itself, and `--watch` or `smdl runs import` from another process
        is seen by a page that reloads."""
        return Subscription()

    @abstractmethod
    def close(self) -> None:
        """Release the store."""

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def runs_query(columns: str, mark: str, order: str, robot: str | None, sm_id: str | None, result: str | None,
               since: float | None, limit: int | None) -> tuple[str, list[Any]]:
    """The SELECT of :meth:`Store.runs` and its arguments, for a backend whose placeholder is
    ``mark`` (``?`` or ``%s``) and whose newest-first order is ``order``."""
    where: list[str] = []
    args: list[Any] = []
    for column, value in (("robot", robot), ("sm_id", sm_id), ("result", result)):
        if value is not None:
            where.append(f"{column} = {mark}")
            args.append(value)
    if since is not None:
        where.append(f"started >= {mark}")
        args.append(since)
    sql = f"SELECT {columns} FROM runs"
    if where:
        sql += " WHERE " + " AND ".join(where)
    sql += f" ORDER BY {order}"
    if limit is not None:
        sql += f" LIMIT {mark}"
        args.append(limit)
    return sql, args
