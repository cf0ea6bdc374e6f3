"""Writing a live run into a store: its events as they come, and a checkpoint per step.

:class:`Recorder` is an event sink beside the events file. Each step's events and its
checkpoint (the state about to run, and the userdata it is entered with) go into the store
in one transaction, so a checkpoint never points past the events the store holds. A store
that fails (locked, full, unwritable) stops the recording, is reported once on stderr, and
changes nothing else: the run goes on, its exit code and its events file are its own.
"""

from __future__ import annotations

import json
import sqlite3
from typing import Any

from smdl.runtime.events import event_json
from smdl.store.base import StoreError
from smdl.store.sqlite import SQLiteStore

_STRICT = json.JSONEncoder(ensure_ascii=False, allow_nan=False).encode


def snapshot(data: dict[str, Any]) -> tuple[str, list[str]]:
    """The userdata as a JSON object, and the keys JSON cannot hold (left out: a partial checkpoint)."""
    try:
        return _STRICT(data), []
    except Exception:  # noqa: BLE001 -- any value can fail to encode; find which keys
        kept, unsaved = {}, []
        for key, value in data.items():
            try:
                if not isinstance(key, str):
                    raise TypeError(key)
                _STRICT(value)
            except Exception:  # noqa: BLE001
                unsaved.append(str(key))
            else:
                kept[key] = value
        return _STRICT(kept), unsaved


class Recorder:
    """The event sink of ``smdl run --store``; never raises."""

    def __init__(self, store: SQLiteStore, board: Any, robot: str, ends: frozenset[str] = frozenset(),
                 spec_sha256: str | None = None, spec_path: str | None = None, resumed_from: str | None = None,
                 err: Any = None) -> None:
        self.store: SQLiteStore | None = store
        self.board = board
        self.robot = robot
        self.ends = ends
        self.spec_sha256 = spec_sha256
        self.spec_path = spec_path
        self.resumed_from = resumed_from
        self.err = err
        self.run_id: str | None = None
        self.pending: list[tuple[dict[str, Any], str]] = []
        self.problem: str | None = None

    def __call__(self, event: dict[str, Any]) -> None:
        if self.store is None:
            return
        try:
            self._take(event)
        except (StoreError, sqlite3.Error, OSError, ValueError, TypeError, KeyError) as exc:
            self.fail(str(exc) or type(exc).__name__)

    def _take(self, event: dict[str, Any]) -> None:
        store = self.store
        assert store is not None
        kind = event.get("event")
        body = event_json(event)
        if kind == "started" and self.run_id is None:
            self.run_id = event["run_id"]
            store.begin_run(event, body, self.robot, self.spec_sha256, self.spec_path, self.resumed_from)
            initial = event.get("initial")
            if isinstance(initial, str):
                store.record(self.run_id, [], (event["seq"], [[initial]], *snapshot(self.board.as_dict())))
            return
        if self.run_id is None:
            return
        self.pending.append((event, body))
        if kind == "transition":
            checkpoint = None
            target = event.get("target")
            if isinstance(target, str) and target not in self.ends:
                path = event.get("path")
                where = [*path[:-1], target] if isinstance(path, list) and path else [target]
                checkpoint = (event["seq"], [where], *snapshot(self.board.as_dict()))
            store.record(self.run_id, self.pending, checkpoint)
            self.pending = []
        elif kind in ("finished", "error"):
            store.record(self.run_id, self.pending, None)
            self.pending = []

    def fail(self, why: str) -> None:
        """Stop recording and say so, once."""
        self.problem = why
        store, self.store = self.store, None
        if store is not None:
            store.close()
        if self.err is not None:
            try:
                self.err.write(f"smdl: warning: the run store stopped recording this run ({why}); the run goes on "
                               "and its --events file, if any, is complete (`smdl runs import FILE` uploads it "
                               "later)\n")
                self.err.flush()
            except (OSError, ValueError):
                pass

    def close(self) -> None:
        if self.store is not None:
            if self.pending and self.run_id is not None:
                try:
                    self.store.record(self.run_id, self.pending, None)
                except (StoreError, sqlite3.Error) as exc:
                    self.fail(str(exc))
                    return
            self.store.close()
            self.store = None
