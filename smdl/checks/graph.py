"""Reachability over a machine's transitions.

Plain breadth-first search over dicts: validation of a spec must start and finish in
the time networkx takes to import (see docs/performance.md), and these two searches
are all the graph theory the checks need. Path covers and shortest paths for test
generation use networkx.
"""

from __future__ import annotations

from collections import deque


def successors(spec) -> dict:
    """State -> the described states its transitions lead to."""
    described = spec.descriptions
    return {
        name: [t for t in state.transitions.values() if t in described]
        for name, state in described.items()
    }


def reachable(start, succ) -> set:
    """Every node reachable from the nodes in ``start`` (included)."""
    seen = set(start)
    queue = deque(seen)
    while queue:
        for nxt in succ.get(queue.popleft(), ()):
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def predecessors(succ) -> dict:
    pred: dict = {}
    for source, targets in succ.items():
        for target in targets:
            pred.setdefault(target, []).append(source)
    return pred


def undefined_targets(spec) -> list:
    """``(state, outcome, target)`` of transitions to a name that is neither a state nor an outcome."""
    known = set(spec.states)
    known.update(spec.descriptions)
    known.update(spec.outcomes)
    return [(s, o, t) for s, o, t in spec.transitions() if t not in known]


def start_states(spec) -> list:
    """Where runs may start: every state marked initial (several only when SM103 fires)."""
    return spec.initial_states
