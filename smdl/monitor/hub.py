"""The in-process broadcaster of newly stored events, which the SSE streams read.

The hub carries no event bodies, only *which* events were stored: ``{run_id: seqs}``.
A stream that is told reads the bodies from the store, so what it sends is what the store
holds, in ``seq`` order, each event once, whoever stored it: this process's ingest, a
``--watch`` thread, or another process on the same database (the PostgreSQL store's
``LISTEN/NOTIFY`` calls :meth:`Hub.notify` from its listening thread).

Each subscriber keeps a set of pending items and an :class:`asyncio.Event`; a burst of
notifications while it is busy coalesces into one wake-up, so a slow client costs the
hub no memory beyond one set. Standard library only.
"""

from __future__ import annotations

import asyncio
from collections.abc import Iterable, Mapping


class TooManyStreams(Exception):
    """The cap on SSE clients is reached."""


class Subscription:
    """One SSE client's mailbox: the seqs (run stream) or run ids (fleet stream) it has yet to read."""

    def __init__(self, hub: Hub, run_id: str | None) -> None:
        self.hub = hub
        self.run_id = run_id
        self.pending: set = set()
        self.wake = asyncio.Event()

    def put(self, items: Iterable) -> None:
        self.pending.update(items)
        self.wake.set()

    def take(self) -> set:
        items, self.pending = self.pending, set()
        self.wake.clear()
        return items

    async def wait(self, timeout_s: float) -> bool:
        """True when something is pending, False after ``timeout_s`` of silence."""
        if self.pending:
            return True
        try:
            await asyncio.wait_for(self.wake.wait(), timeout_s)
        except asyncio.TimeoutError:
            return bool(self.pending)
        return True

    def close(self) -> None:
        self.hub._drop(self)

    def __enter__(self) -> Subscription:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Hub:
    """Who listens to which run (and to the fleet), and how they are told of new events."""

    def __init__(self, max_clients: int = 200) -> None:
        self.max_clients = max_clients
        self.loop: asyncio.AbstractEventLoop | None = None
        self.runs: dict[str, set[Subscription]] = {}
        self.fleet: set[Subscription] = set()
        self.notified = 0  # notifications delivered (tests and figures)

    @property
    def clients(self) -> int:
        return len(self.fleet) + sum(len(subs) for subs in self.runs.values())

    def bind(self, loop: asyncio.AbstractEventLoop | None = None) -> None:
        """Deliver on ``loop`` (the server's; default: the running one). Called at start-up."""
        self.loop = loop if loop is not None else asyncio.get_running_loop()

    def subscribe(self, run_id: str | None) -> Subscription:
        """A mailbox for one run's new events, or (``None``) for every run's changes;
        TooManyStreams at the cap. Call from the event loop."""
        if self.clients >= self.max_clients:
            raise TooManyStreams(f"{self.max_clients} streams are open already")
        sub = Subscription(self, run_id)
        if run_id is None:
            self.fleet.add(sub)
        else:
            self.runs.setdefault(run_id, set()).add(sub)
        return sub

    def _drop(self, sub: Subscription) -> None:
        if sub.run_id is None:
            self.fleet.discard(sub)
            return
        subs = self.runs.get(sub.run_id)
        if subs is not None:
            subs.discard(sub)
            if not subs:
                del self.runs[sub.run_id]

    def notify(self, stored: Mapping[str, Iterable[int]]) -> None:
        """Tell the streams that these ``{run_id: seqs}`` are stored. Safe from any thread
        (the ingest, a watcher, a database listener); does nothing before :meth:`bind`."""
        loop = self.loop
        if loop is None or not stored or loop.is_closed():
            return
        try:
            running = asyncio.get_running_loop()
        except RuntimeError:
            running = None
        if running is loop:
            self._deliver(stored)
        else:
            frozen = {run_id: tuple(seqs) for run_id, seqs in stored.items()}
            try:
                loop.call_soon_threadsafe(self._deliver, frozen)
            except RuntimeError:  # the loop closed meanwhile: nobody is listening
                pass

    def _deliver(self, stored: Mapping[str, Iterable[int]]) -> None:
        self.notified += 1
        for run_id, seqs in stored.items():
            subs = self.runs.get(run_id)
            if subs:
                seqs = tuple(seqs)
                for sub in subs:
                    sub.put(seqs)
        if self.fleet:
            for sub in self.fleet:
                sub.put(stored.keys())
