"""Writing a live run into a store: its events as they come, and a checkpoint per step.

:class:`Recorder` is an event sink beside the events file. The run's thread takes a copy
of the userdata at each step (the checkpoint: the state about to run, and the userdata it
is entered with) and queues it with the step's events and their lines (the events file's
own lines when there is one); a writer thread, which gets only part of the interpreter,
just inserts what is queued, whole steps at a time, each batch in one transaction, so a
checkpoint never points past the events the store holds, and a run never waits for its
store. The copy is ``marshal``'s (plain values only: a third to a twentieth of the time of
JSON text, which is written only for the one checkpoint of a batch that is stored); a
userdata that marshal cannot copy is taken as JSON at once, as is every later one of a run
whose copies JSON could not hold. What the run's thread queues per step is plain values (the
step's ``events`` row, where it leads, the copy), never a container the garbage collector
would count and walk; the writer hands the store a batch as the columns of its rows
(:meth:`Store.record_rows`), which SQLite inserts with a few large statements and no work per
event in Python. When the run waits in a state, the queue is empty and everything so far is
committed. A store that fails (locked,
full, unwritable) or falls behind by more than the queue holds stops the recording, is said
once on stderr, and changes nothing else: the run goes on, its exit code and its events file
are its own.
"""

from __future__ import annotations

import json
import marshal
import threading
import time
from collections import deque
from typing import Any

from smdl.runtime.events import event_json, one_shot
from smdl.store.base import Store, StoreError
from smdl.store.ingest import state_of

_STRICT = one_shot(json.JSONEncoder(ensure_ascii=False, allow_nan=False))
MARSHAL_VERSION = 2  # no shared references: faster, and a container inside itself fails (JSON cannot hold it)
QUEUE_STEPS = 100_000  # steps the writer may fall behind before the recording stops
BATCH = 5_000  # at most this many queued items per transaction
IDLE_S = 0.02  # how long the writer waits between batches: larger batches, fewer turns taken from the run
# A queued item: (run_id, seq, stamp, event, state, body, extra, checkpoint), the first six the step's
# `events` row (run_id None: a checkpoint alone); extra: a flat step's target, else the event itself.
# Its values go into the queue one by one (one `extend`, which no other thread interrupts), not as a
# tuple: a tuple kept per step, with the garbage collector counting it, made the collector run every
# 700 steps and cost the run's thread a fifth more; values that are no container it never counts.
WIDTH = 8
CLOSE_WAIT_S = 60.0  # how long the end of a run waits for the writer to store what is queued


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


class Places:
    """Where a composed machine's transitions lead, for its checkpoints: the states of each machine
    by the machine's path, and the paths of its concurrences. A transition to an outcome of a nested
    machine leads nowhere yet (its parent's transition follows), and inside a concurrence the
    concurrence's own checkpoint stays: a concurrence resumes whole. ``start``: where a resumed
    run starts (its first checkpoint)."""

    def __init__(self, machines: dict[tuple[str, ...], frozenset[str]], concurrences: frozenset[tuple[str, ...]],
                 start: tuple[str, ...] = ()) -> None:
        self.machines = machines
        self.concurrences = concurrences
        self.start = start

    def after(self, path: Any, target: str) -> list[str] | None:
        """The path of the state a transition of state ``path`` to ``target`` enters (None: no checkpoint)."""
        machine = tuple(path[:-1]) if isinstance(path, list) and path else ()
        states = self.machines.get(machine)
        if states is None or target not in states:
            return None
        where = (*machine, target)
        if any(where[:depth] in self.concurrences for depth in range(1, len(where))):
            return None
        return list(where)


class Recorder:
    """The event sink of ``smdl run --store``; never raises, never waits for the store."""

    def __init__(self, store: Store, board: Any, robot: str, ends: frozenset[str] = frozenset(),
                 spec_sha256: str | None = None, spec_path: str | None = None, resumed_from: str | None = None,
                 err: Any = None, places: Places | None = None, lines: Any = None) -> None:
        self.store = store
        self.board = board
        self.entries = vars(board)  # the userdata's own dict: read at each step, never copied
        self.robot = robot
        self.ends = ends
        self.meta = (spec_sha256, spec_path, resumed_from)
        self.err = err
        self.places = places  # a composed machine's: where each transition leads
        self.lines = lines  # the run's events file writer (its `last` line is each event's body), or None
        self.run_id: str | None = None
        self.seq = 0  # the last event's
        self.where: list[list[str]] | str | None = None  # the newest checkpoint's path(s) (a flat machine's: its state)
        self.problem: str | None = None
        self.queue: deque = deque()  # appending is atomic: the run's thread takes no lock
        self.ended = threading.Event()
        self.stopped = False
        self.copies = True  # userdata copied by marshal, made JSON by the writer (off once JSON could not hold one)
        self.fast = False  # a flat machine's steps take the inline way (from its `started` on, while copies last)
        self.thread = threading.Thread(target=self._write, name="smdl-store-writer", daemon=True)
        self.thread.start()

    # -- the run's thread ---------------------------------------------------------------------

    def __call__(self, event: dict[str, Any]) -> None:
        if self.stopped:
            return
        try:
            # each event's line: the events file's, else made here, so the writer thread (which gets
            # about half of the interpreter when the run never waits) has only the inserts left to do
            written = self.lines.last if self.lines is not None else None
            line = written[1] if written is not None and written[0] is event else event_json(event)
            queue = self.queue
            state = event.get("state")
            if event["event"] == "transition" and self.fast and type(state) is str and "path" not in event:
                # a flat machine's step, the common case, inline: this runs at every step. The item is
                # the step's events row and where it leads, and the checkpoint is the marshal copy alone.
                seq = self.seq = event["seq"]
                target = event["target"]
                if target is None or target in self.ends:
                    queue.extend((self.run_id, seq, event["stamp"], "transition", state, line, target, None))
                else:
                    self.where = target
                    try:
                        copied: Any = marshal.dumps(self.entries, MARSHAL_VERSION)
                    except Exception:  # noqa: BLE001 -- not plain data (an object, a cycle): JSON names it
                        self.copies = self.fast = False
                        copied = self._userdata(seq, [[target]])
                    queue.extend((self.run_id, seq, event["stamp"], "transition", state, line, target, copied))
            else:
                checkpoint = self._checkpoint(event)
                queue.extend((self.run_id, event["seq"], event["stamp"], event["event"], state_of(event), line,
                              event, checkpoint))
            if len(queue) > WIDTH * QUEUE_STEPS:
                self.fail(f"it fell more than {QUEUE_STEPS:,} events behind the run")
                queue.clear()
        except Exception as exc:  # noqa: BLE001 -- never let the store stop a run
            self.fail(str(exc) or type(exc).__name__)

    def _checkpoint(self, event: dict[str, Any]) -> tuple | None:
        kind = event["event"]
        self.seq = event["seq"]
        if kind == "transition":
            target = event["target"]
            if target is None or target in self.ends:
                return None
            if self.places is None:
                where = [target]
            else:
                where = self.places.after(event.get("path"), target)  # type: ignore[assignment]
                if where is None:
                    return None
            self.where = paths = [where]
            if self.copies:
                try:
                    return event["seq"], paths, marshal.dumps(self.entries, MARSHAL_VERSION)
                except Exception:  # noqa: BLE001 -- a value that is not plain data (an object, a cycle): JSON names it
                    self.copies = self.fast = False
            return self._userdata(event["seq"], paths)
        if kind == "started" and self.run_id is None:
            self.run_id = event["run_id"]
            self.fast = self.places is None and self.copies
            initial = event.get("initial")
            if self.places is not None and self.places.start:
                self.where = [list(self.places.start)]
            elif isinstance(initial, str):
                self.where = [[initial]]
            else:
                return None
            return (event["seq"], self.where, *snapshot(self.entries))
        return None

    def _userdata(self, seq: int, where: list[list[str]]) -> tuple:
        """A checkpoint of the userdata as it is now, as JSON: ``(seq, paths, JSON, unsaved keys)``.
        (The common cases, in :meth:`__call__` and :meth:`_checkpoint`, are ``marshal`` bytes alone and
        ``(seq, paths, marshal bytes)``, which the writer makes JSON of if it stores that one.)"""
        try:
            return seq, where, _STRICT(self.entries), []
        except Exception:  # noqa: BLE001 -- a value JSON cannot hold: the slow way names it
            return (seq, where, *snapshot(self.entries))

    def save_now(self) -> None:
        """The mas bridge (a state's ``save_current_state()``): a checkpoint now, of the state running
        and the userdata as it is at this moment. Inside a concurrence it does nothing: a concurrence
        resumes whole, with the userdata it was entered with."""
        where = self.where
        if self.stopped or where is None or self.run_id is None:
            return
        if isinstance(where, str):  # a flat machine's state, as the step's fast path keeps it
            where = [[where]]
        if self.places is not None and tuple(where[0]) in self.places.concurrences:
            return
        try:
            self.queue.extend((None, self.seq, None, None, None, None, None, (self.seq, where, *snapshot(self.entries))))
        except Exception as exc:  # noqa: BLE001 -- never let the store stop a run
            self.fail(str(exc) or type(exc).__name__)

    def fail(self, why: str) -> None:
        """Stop recording and say so, once."""
        if self.stopped:
            return
        self.stopped = True
        self.problem = why
        if self.err is not None:
            try:
                self.err.write(f"smdl: warning: the run store stopped recording this run ({why}); the run goes on "
                               "and its --events file, if any, is complete (`smdl runs import FILE` uploads it "
                               "later)\n")
                self.err.flush()
            except (OSError, ValueError):
                pass

    def close(self) -> None:
        """Store what is queued (waiting at most CLOSE_WAIT_S), then release the store."""
        self.ended.set()
        self.thread.join(CLOSE_WAIT_S)
        if self.thread.is_alive():
            self.fail(f"it had not stored the run {CLOSE_WAIT_S:g} s after it ended")
            return
        self.store.close()

    # -- the writer thread ----------------------------------------------------------------------

    def _write(self) -> None:
        started = False
        pending = self.queue
        while True:
            done = self.ended.is_set()  # read before draining: nothing is queued after the run ended
            take = pending.popleft
            # only the writer takes from the queue; whole items, as each was put in at once
            values = [take() for _ in range(min(len(pending) // WIDTH, BATCH) * WIDTH)]
            if not values and not done:
                time.sleep(IDLE_S)
                continue
            if not self.stopped and values:
                try:
                    started = self._store(values, started)
                except (StoreError, OSError, ValueError, TypeError, KeyError) as exc:  # a backend's own errors are StoreError
                    self.fail(str(exc) or type(exc).__name__)
            if done and not pending:
                return
            if len(values) < BATCH * WIDTH and not done:
                time.sleep(IDLE_S)  # a batch that did not fill: let the run go on a while

    def _store(self, values: list, started: bool) -> bool:
        """Store the queued items ``values`` (:data:`WIDTH` values each, one after the other)."""
        store = self.store
        if not started:
            first = tuple(values[:WIDTH])
            if first[3] != "started":
                return False
            event, checkpoint = first[6], first[7]
            store.begin_run(event, first[5], self.robot, *self.meta)
            del values[:WIDTH]
            if checkpoint is not None:
                store.record(event["run_id"], [], [self._json(first)])
        if values and self.run_id is not None:
            if None in values[0::WIDTH]:  # a mas bridge's checkpoint, which has no event (rare): not a row
                items = [values[at:at + WIDTH] for at in range(0, len(values), WIDTH)]
                rows = [value for item in items if item[0] is not None for value in item]
            else:
                rows = values
            kinds, extras, checkpoints = values[3::WIDTH], values[6::WIDTH], values[7::WIDTH]
            newest = None  # only the newest checkpoint is stored: no reader sees the ones before it
            for at in range(len(checkpoints) - 1, -1, -1):
                if checkpoints[at] is not None:
                    newest = tuple(values[at * WIDTH:(at + 1) * WIDTH])
                    break
            moves: list[tuple[dict[str, Any], str]] = []  # what the runs row follows: the newest step ...
            for at in range(len(kinds) - 1, -1, -1):
                if kinds[at] == "transition":
                    seq, stamp, _, state, body, extra = values[at * WIDTH + 1:at * WIDTH + 7]
                    moves.append((extra if type(extra) is dict else {"event": "transition", "seq": seq, "stamp": stamp,
                                                                     "state": state, "target": extra}, body))
                    break
            if "finished" in kinds:  # ... and the end (a run's last event, or a nested machine's)
                moves += [(extras[at], values[at * WIDTH + 5]) for at, kind in enumerate(kinds) if kind == "finished"]
            columns = (rows[1::WIDTH], rows[2::WIDTH], rows[3::WIDTH], rows[4::WIDTH], rows[5::WIDTH])
            store.record_rows(self.run_id, columns, moves, [] if newest is None else [self._json(newest)])
        return True

    def _json(self, item: tuple) -> tuple[int, list[list[str]], str, list[str]]:
        """A queued item's checkpoint as the store takes it, ``(seq, paths, userdata JSON, the keys JSON
        cannot hold)`` (a flat machine's step's is its marshal copy alone: its seq and target are the item's)."""
        checkpoint = item[7]
        if isinstance(checkpoint, bytes):
            seq, where, copied = item[1], [[item[6]]], checkpoint
        elif len(checkpoint) == 4:
            return checkpoint  # type: ignore[no-any-return]
        else:
            seq, where, copied = checkpoint
        data = marshal.loads(copied)
        try:
            return seq, where, _STRICT(data), []
        except Exception:  # noqa: BLE001 -- not JSON (bytes, a set, NaN): named, and later steps take JSON at once
            self.copies = self.fast = False
            return (seq, where, *snapshot(data))
