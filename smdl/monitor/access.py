"""One store shared by the server's threads, and what an ingest stored (standard library only).

A store's connection serves one caller at a time: :class:`Locked` wraps every method call
of the store in one lock, so the HTTP handlers (run in a thread pool), the ``--watch``
thread and the retention task can share it. Handlers call it through
``await run_in_threadpool(store.method, ...)`` so the event loop never waits on the disk.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any


class Locked:
    """``store`` with each method call taken under one re-entrant lock; other attributes as they are."""

    def __init__(self, store: Any) -> None:
        self._inner = store
        self.lock = threading.RLock()

    @property
    def inner(self) -> Any:
        return self._inner

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._inner, name)
        if not callable(value):
            return value
        lock = self.lock

        def locked(*args: Any, **kwargs: Any) -> Any:
            with lock:
                return value(*args, **kwargs)

        locked.__name__ = name
        return locked


def keys(lines: Sequence[bytes | str], rejected: Iterable[int], run_id: str | None = None) -> dict[str, list[int]]:
    """``{run_id: seqs}`` of the lines an ingest took (``rejected``: the 1-based numbers it refused),
    by the store's own rule: a line without ``run_id`` belongs to the last ``started`` before it,
    else to ``run_id``."""
    refused = set(rejected)
    found: dict[str, list[int]] = {}
    current = run_id
    for number, raw in enumerate(lines, 1):
        if number in refused or not raw.strip():
            continue
        try:
            event = json.loads(raw)
        except (ValueError, RecursionError):
            continue
        if not isinstance(event, dict):
            continue
        owner = event.get("run_id") or current
        if event.get("event") == "started":
            current = owner
        seq = event.get("seq")
        if isinstance(owner, str) and type(seq) is int:
            found.setdefault(owner, []).append(seq)
    return found


def ingest_and_tell(store: Any, lines: Sequence[bytes | str], robot: str, run_id: str | None,
                    tell: Callable[[dict[str, list[int]]], None]) -> Any:
    """Ingest ``lines`` and tell ``tell`` what was stored (duplicates too: streams skip what they sent)."""
    report = store.ingest(lines, robot, run_id=run_id)
    if report.stored:
        stored = getattr(report, "keys", None)  # a store that does not say: read them from the lines
        tell(stored if stored else keys(lines, (number for number, _ in report.rejected), run_id))
    return report
