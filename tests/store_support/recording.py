"""What the live-run recorder's tests share: rows and events of a small run, and a store whose
writer waits at the run's first write until the test lets it go."""

from __future__ import annotations

import json
import threading

from smdl.store.sqlite import SQLiteStore


def rows(run_id: str, count: int, first: int = 1) -> list[tuple]:
    """``events`` rows of ``count`` transitions from ``first`` on (some with no state, bodies with non-ASCII)."""
    return [(run_id, seq, 1.0 + seq, "transition", "A" if seq % 2 else None, json.dumps({"seq": seq, "é": "\u2028"}))
            for seq in range(first, first + count)]


def started(run_id: str = "r1") -> dict:
    return {"event": "started", "seq": 0, "stamp": 1.0, "run_id": run_id, "sm_id": "sm", "initial": "A",
            "transitions": []}


def step(seq: int, source: str, target: str | None) -> dict:
    return {"event": "transition", "seq": seq, "stamp": 1.0 + seq, "state": source, "outcome": "next",
            "target": target, "duration_s": 0.5}


class Gated(SQLiteStore):
    """A store whose writer waits at the run's first write until the test opens the gate."""

    def __init__(self, path: str) -> None:
        super().__init__(path)
        self.gate = threading.Event()

    def begin_run(self, *args, **kwargs) -> None:
        assert self.gate.wait(60)
        super().begin_run(*args, **kwargs)
