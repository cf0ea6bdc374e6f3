"""Server-sent events: the framing, and which of a run's events a stream has sent (standard library only)."""

from __future__ import annotations

import json
from typing import Any

MAX_HOLES = 1000  # gaps below the newest sent seq a stream remembers, to send their late arrivals


def frame(data: str, event_id: int | None = None, event: str | None = None) -> bytes:
    """One SSE message. A body holding a line break (a robot's JSON may have a CR between
    tokens) is split over several ``data:`` lines, which the client joins with LF."""
    parts = []
    if event is not None:
        parts.append(f"event: {event}\n")
    if event_id is not None:
        parts.append(f"id: {event_id}\n")
    for line in data.splitlines() or [""]:
        parts.append(f"data: {line}\n")
    parts.append("\n")
    return "".join(parts).encode("utf-8", "backslashreplace")


PING = b": ping\n\n"


def last_event_id(value: str | None) -> int:
    """The ``seq`` a client's ``Last-Event-ID`` names (-1: none, send everything)."""
    if value is None:
        return -1
    value = value.strip()
    if not value.isdigit() or len(value) > 19:
        return -1
    return int(value)


class Sent:
    """The seqs a run stream has sent: all up to ``upto`` but the remembered holes."""

    def __init__(self, after: int = -1) -> None:
        self.upto = after
        self.holes: list[list[int]] = []  # [first, last] ranges below upto not sent yet

    def wanted(self, seq: int) -> bool:
        if seq > self.upto:
            return True
        return any(first <= seq <= last for first, last in self.holes)

    def mark(self, seq: int) -> None:
        if seq > self.upto:
            if seq > self.upto + 1 and len(self.holes) < MAX_HOLES:
                self.holes.append([self.upto + 1, seq - 1])
            self.upto = seq
            return
        for index, (first, last) in enumerate(self.holes):
            if first <= seq <= last:
                parts = [p for p in ([first, seq - 1], [seq + 1, last]) if p[0] <= p[1]]
                self.holes[index:index + 1] = parts
                return


def run_change(row: dict[str, Any], before: tuple | None) -> str | None:
    """What changed in a run row since ``before`` (its ``(state, finished, result)``): ``started``,
    ``state`` or ``finished``; ``progress`` when only new events came; None when nothing."""
    now = (row.get("state"), row.get("finished"), row.get("result"), row.get("last_seq"))
    if before is None:
        return "finished" if row.get("finished") is not None else "started"
    if now[1:3] != before[1:3]:
        return "finished"
    if now[0] != before[0]:
        return "state"
    if now[3] != before[3]:
        return "progress"
    return None


def key_of(row: dict[str, Any]) -> tuple:
    return (row.get("state"), row.get("finished"), row.get("result"), row.get("last_seq"))


def dumps(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, separators=(",", ":"))
