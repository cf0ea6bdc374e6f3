"""Statistics of one machine over its stored runs: the numbers `smdl runs coverage` and the
monitor's statistics page (``GET /api/machines/{sm_id}/stats``) both show, computed once here.

Everything comes from the stored ``transition`` events (a state ran and returned): per state
(by its path, ``PICK/GRASP`` inside a nested machine) how often it ran, its outcomes with
counts and its durations; per transition (the state's path and the outcome it returned) how
often it was taken. Standard library only.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

Key = tuple[tuple[str, ...], str | None]  # (the state's path, the outcome it returned)


@dataclass
class StateFigures:
    """One state over the runs: its outcomes with counts and how long each run of it took."""

    path: tuple[str, ...]
    outcomes: dict[str | None, int] = field(default_factory=dict)
    durations: list[float] = field(default_factory=list)

    @property
    def entries(self) -> int:
        return sum(self.outcomes.values())

    def as_json(self) -> dict[str, Any]:
        return {"path": list(self.path), "name": "/".join(self.path), "entries": self.entries,
                "outcomes": [{"outcome": outcome, "count": count} for outcome, count in self.outcomes.items()],
                "duration_s": spread(self.durations)}


@dataclass
class MachineStats:
    """A machine's stored runs: how many, the figures of each state, the times each transition was taken."""

    sm_id: str
    runs: int = 0
    results: dict[str, int] = field(default_factory=dict)
    states: dict[tuple[str, ...], StateFigures] = field(default_factory=dict)
    taken: dict[Key, int] = field(default_factory=dict)
    started_event: str = "{}"  # the newest run's `started` event: the machine's structure

    def add(self, event: dict[str, Any]) -> None:
        """Count one stored event (only ``transition`` events count)."""
        if event.get("event") != "transition":
            return
        path = path_of(event)
        if path is None:
            return
        outcome = event.get("outcome") if isinstance(event.get("outcome"), str) else None
        figures = self.states.get(path)
        if figures is None:
            figures = self.states[path] = StateFigures(path)
        figures.outcomes[outcome] = figures.outcomes.get(outcome, 0) + 1
        seconds = event.get("duration_s")
        if isinstance(seconds, (int, float)) and not isinstance(seconds, bool) and seconds == seconds \
                and abs(seconds) != float("inf"):
            figures.durations.append(float(seconds))
        key = (path, outcome)
        self.taken[key] = self.taken.get(key, 0) + 1

    def transitions(self) -> list[dict[str, Any]]:
        """Every transition of the newest run's structure with the times taken, then those
        taken that the structure does not have (an older version of the machine)."""
        listed: list[dict[str, Any]] = []
        seen: set[Key] = set()
        for machine, edges in structure(self.started_event).items():
            for edge in edges:
                key = ((*machine, edge["source"]), edge["name"])
                if key in seen:
                    continue
                seen.add(key)
                listed.append({"machine": "/".join(machine), "source": edge["source"], "name": edge["name"],
                               "target": edge["target"], "path": list(key[0]), "taken": self.taken.get(key, 0)})
        for (path, outcome), count in self.taken.items():
            if (path, outcome) not in seen and outcome is not None:
                listed.append({"machine": "/".join(path[:-1]), "source": path[-1], "name": outcome, "target": None,
                               "path": list(path), "taken": count})
        return listed

    def as_json(self) -> dict[str, Any]:
        return {"sm_id": self.sm_id, "runs": self.runs, "results": self.results,
                "states": [figures.as_json() for figures in self.states.values()],
                "transitions": self.transitions()}


def path_of(event: dict[str, Any]) -> tuple[str, ...] | None:
    """The path of the state an event is about (``("PICK", "GRASP")``; ``("A",)`` in a flat machine)."""
    path = event.get("path")
    if isinstance(path, list) and path and all(isinstance(part, str) for part in path):
        return tuple(path)
    state = event.get("state")
    return (state,) if isinstance(state, str) else None


def load(body: str) -> dict[str, Any]:
    """One stored event body as a dict ({} for a body that is not a JSON object)."""
    try:
        event = json.loads(body)
    except (ValueError, RecursionError):
        return {}
    return event if isinstance(event, dict) else {}


def structure(started_event: str) -> dict[tuple[str, ...], list[dict[str, str]]]:
    """The transitions of each machine a ``started`` event describes, keyed by the machine's path
    (``()`` for the root): its ``machines`` in a composed run, else its ``transitions``."""
    started = load(started_event)
    found: dict[tuple[str, ...], list[dict[str, str]]] = {}
    machines = started.get("machines")
    if isinstance(machines, dict):
        for key, edges in machines.items():
            if isinstance(key, str):
                found[tuple(key.split("/")) if key else ()] = _edges(edges)
    if () not in found:
        found = {(): _edges(started.get("transitions")), **found}
    return found


def _edges(value: Any) -> list[dict[str, str]]:
    if not isinstance(value, list):
        return []
    return [{"source": edge["source"], "target": edge["target"], "name": edge["name"]} for edge in value
            if isinstance(edge, dict) and all(isinstance(edge.get(key), str) for key in ("source", "target", "name"))]


def machine_stats(store: Any, sm_id: str, since: float | None = None, rows: Iterable[Any] | None = None) -> MachineStats:
    """The statistics of the stored runs of ``sm_id`` (started at or after ``since``)."""
    stats = MachineStats(sm_id)
    chosen = list(rows) if rows is not None else store.runs(sm_id=sm_id, since=since)
    for row in chosen:
        if stats.runs == 0 and row.started_event:
            stats.started_event = row.started_event  # newest first: the machine as it is now
        stats.runs += 1
        if row.result is not None:
            stats.results[row.result] = stats.results.get(row.result, 0) + 1
        for _, body in store.events(row.run_id):
            stats.add(load(body))
    return stats


def quantile(ordered: list[float], fraction: float) -> float:
    """The ``fraction`` quantile of sorted values, interpolated between the two nearest ranks."""
    if len(ordered) == 1:
        return ordered[0]
    place = fraction * (len(ordered) - 1)
    low = int(place)
    high = min(low + 1, len(ordered) - 1)
    return ordered[low] + (ordered[high] - ordered[low]) * (place - low)


def spread(values: list[float]) -> dict[str, float] | None:
    """min, quartiles, median, p90 and max of durations (None when there are none): a box plot's numbers."""
    if not values:
        return None
    ordered = sorted(values)
    return {"count": len(ordered), "min": ordered[0], "q1": quantile(ordered, 0.25),
            "median": quantile(ordered, 0.5), "q3": quantile(ordered, 0.75), "p90": quantile(ordered, 0.9),
            "max": ordered[-1]}
