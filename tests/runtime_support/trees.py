"""Scripted fakes for composed machines: one per leaf path, and a release order for concurrent leaves.

Leaves of concurrent branches run in threads; a :class:`Turns` makes the order in which
they return scripted (each waits for its turn, or for preemption, with a deadline), so the
runtime and the executor decide every concurrence the same way.
"""

from __future__ import annotations

import json
import threading

from smdl.runtime.tree import TreeTable

DEADLINE_S = 10


class Turns:
    """The order in which gated leaves (by path text) may return; a path in ``hold`` returns only
    once preempted (so a concurrence decides before it), and the ordered ones wait until every
    held one has started (so what was entered before the decision is scripted too); a path in
    neither never waits."""

    def __init__(self, order=(), hold=()) -> None:
        self.order = list(order)
        self.hold = frozenset(hold)
        self.cond = threading.Condition()
        self.started: set = set()

    def _turn(self, key, fake) -> bool:
        return fake.preempted or (key not in self.hold and self.hold <= self.started
                                  and bool(self.order) and self.order[0] == key)

    def wait(self, key, fake) -> None:
        with self.cond:
            self.started.add(key)
            self.cond.notify_all()
            if key in self.order or key in self.hold:
                released = self.cond.wait_for(lambda: self._turn(key, fake), DEADLINE_S)
                assert released, f"{key} never got its turn"

    def done(self, key) -> None:
        with self.cond:
            if self.order and self.order[0] == key:
                self.order.pop(0)
            self.cond.notify_all()


class Gated:
    """A fake leaf: scripted outcomes, then ``fallback``; waits for its turn; preemptable."""

    def __init__(self, key, script, fallback, turns: Turns) -> None:
        self.key, self.script, self.fallback, self.turns = key, list(script), fallback, turns
        self.preempted = False

    def execute(self, userdata):
        self.turns.wait(self.key, self)
        userdata["calls"] = userdata.get("calls", 0) + 1
        outcome = self.script.pop(0) if self.script else self.fallback
        self.turns.done(self.key)
        if outcome is None:
            raise RuntimeError("script exhausted")
        return outcome

    def request_preempt(self) -> None:
        with self.turns.cond:
            self.preempted = True
            self.turns.cond.notify_all()


def _escapes(table) -> dict:
    """For each state of one machine, an outcome that leads closer to a machine outcome."""
    distance = {name: 0 for name in table.outcomes}
    best: dict = {}
    changed = True
    while changed:
        changed = False
        for source, row in table.transitions.items():
            for outcome, target in row.items():
                if target in distance and distance.get(source, 1 << 30) > distance[target] + 1:
                    distance[source], best[source] = distance[target] + 1, outcome
                    changed = True
    return best


def leaf_fallbacks(spec) -> dict:
    """Every leaf's path text and its way-out outcome (a branch leaf: the first the outcome map names)."""
    tree = TreeTable(spec)
    found = {}
    for node in tree.root.walk():
        escapes = _escapes(node.table)
        for name in node.table.plan:
            found["/".join((*node.path, name))] = escapes.get(name)
        for concurrence in (inner for state in node.concurrences.values() for inner in state.walk()):
            for name, branch in concurrence.branches.items():
                if branch.kind == "leaf":
                    named = [o for condition in concurrence.outcome_map.values() for b, o in condition.items()
                             if b == name]
                    first = named[0] if named else None
                    found["/".join(branch.path)] = first[0] if isinstance(first, (list, tuple)) else first
    return dict(sorted(found.items()))


def tree_states(spec, scripts: dict, order=(), hold=()) -> dict:
    """Fresh gated fakes for every leaf path, sharing one release order."""
    turns = Turns(order, hold)
    return {key: Gated(key, scripts.get(key, ()), fallback, turns) for key, fallback in leaf_fallbacks(spec).items()}


def unordered(events) -> list:
    """Events of a run with threads: without ``seq``, as a sorted multiset (their written order
    between branches depends on scheduling; what was written does not)."""
    return sorted(json.dumps({k: v for k, v in e.items() if k != "seq"}, sort_keys=True, default=str) for e in events)
