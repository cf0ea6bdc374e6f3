"""Runs through a machine that together take every transition, and a shortest run per outcome.

A run starts in the initial state and ends with the first transition to an outcome,
so a suite needs at least one run per transition into an outcome. The cover is greedy:
take an untaken transition between states where there is one (retry self-loops first),
else walk to the nearest state that has one; when none is left within reach, end with
the nearest untaken transition into an outcome, else the shortest way out. The searches
are breadth-first, in the order networkx's ``bfs_edges`` visits the states.

Where no outcome can be reached from where a run stands (an endless machine with
``outcomes = []``, or a part of a machine with no way out), the run stops there: the
state it entered last asks the machine to preempt itself, and the run ends PREEMPTED
right after the last transition it was needed for.
"""

from __future__ import annotations

from itertools import pairwise
from typing import NamedTuple


class Step(NamedTuple):
    state: str
    outcome: str  # what the state returns
    target: str


# In a script, the visit on which a state asks the machine to preempt itself.
PREEMPT = None


class Run(NamedTuple):
    steps: tuple
    stop: str | None = None  # the state the run is preempted in (no outcome is reachable from it), else None

    @property
    def trace(self) -> list:
        """The states entered, in order."""
        return [step.state for step in self.steps] + ([self.stop] if self.stop is not None else [])

    @property
    def outcome(self) -> str | None:
        """The machine outcome the run ends with; None for a run that ends preempted."""
        return None if self.stop is not None else self.steps[-1].target

    def script(self) -> dict:
        """State -> the outcomes it must return, one per visit (first visit first); :data:`PREEMPT` to stop."""
        script: dict = {}
        for step in self.steps:
            script.setdefault(step.state, []).append(step.outcome)
        if self.stop is not None:
            script.setdefault(self.stop, []).append(PREEMPT)
        return script


class Cover(NamedTuple):
    runs: tuple  # of Run
    transitions: tuple  # every transition of the spec, as Step
    uncoverable: tuple  # transitions of states the initial state cannot reach

    @property
    def length(self) -> int:
        return sum(len(run.steps) for run in self.runs)


class _Machine:
    """The spec as the searches see it: transitions by state, successors in document order.

    Searches visit successors in the order networkx's ``bfs_edges`` does on a DiGraph built
    from the rows (first mention of a target first), so a path is the one it would give.
    The breadth-first tree from the initial state is built once and shared by every search
    that starts there; a search for states whose set only shrinks (untaken transitions)
    keeps its place in that tree between calls, so all of them together read it once.
    """

    def __init__(self, spec):
        self.initial = spec.initial_state
        self.outcomes = set(spec.outcomes)
        self.rows = {name: list(state.transitions.items()) for name, state in spec.descriptions.items()}
        self.successors = {name: list(dict.fromkeys(t for _, t in row if t in self.rows)) for name, row in self.rows.items()}
        self._first = {name: {t: o for o, t in reversed(row)} for name, row in self.rows.items()}  # target -> first outcome
        self._graph = None
        self._tree: tuple | None = None  # (states in breadth-first order from the initial state, parent of each)
        self._cursors: dict = {}  # search name -> index in the tree's order before which no state is wanted
        self.reachable = set(self._initial_tree()[0]) if self.initial in self.rows else set()

    @property
    def graph(self):
        """The networkx DiGraph of the states (built on first use)."""
        if self._graph is None:
            import networkx as nx  # type: ignore[import-untyped]

            self._graph = nx.DiGraph()
            self._graph.add_nodes_from(self.rows)
            for state, targets in self.successors.items():
                self._graph.add_edges_from((state, target) for target in targets)
        return self._graph

    def outcome_of(self, source: str, target: str) -> str:
        """The first outcome (document order) leading from ``source`` to ``target``."""
        return self._first[source][target]

    def walk(self, path) -> list:
        return [Step(a, self.outcome_of(a, b), b) for a, b in pairwise(path)]

    def _initial_tree(self) -> tuple:
        if self._tree is None:
            order = [self.initial]
            parent = {self.initial: None}
            successors = self.successors
            for here in order:  # grows while it is read: a queue
                for target in successors[here]:
                    if target not in parent:
                        parent[target] = here
                        order.append(target)
            self._tree = (order, parent)
        return self._tree

    def nearest(self, start: str, wanted, shrinking: str | None = None) -> list | None:
        """The shortest path from ``start`` to a state for which ``wanted(state)``, or None.

        Of several at the same distance, the first found breadth-first. ``shrinking`` names a
        search whose wanted states only ever become unwanted: from the initial state it
        resumes where its last call stopped.
        """
        if wanted(start):
            return [start]
        if start == self.initial and self.initial in self.rows:
            order, parent = self._initial_tree()
            index = self._cursors.get(shrinking, 1) if shrinking else 1
            while index < len(order) and not wanted(order[index]):
                index += 1
            if shrinking:
                self._cursors[shrinking] = index
            return None if index == len(order) else _path(parent, order[index])
        parent = {start: None}
        queue = [start]
        successors = self.successors
        for here in queue:  # grows while it is read: a queue
            for target in successors[here]:
                if target not in parent:
                    parent[target] = here
                    if wanted(target):
                        return _path(parent, target)
                    queue.append(target)
        return None


def _path(parent: dict, end: str) -> list:
    """The path from the root of ``parent`` (a breadth-first tree) to ``end``."""
    path = [end]
    while parent[path[-1]] is not None:
        path.append(parent[path[-1]])
    return path[::-1]


def cover(spec) -> Cover:
    """Runs that together take every transition of the states the initial state reaches."""
    machine = _Machine(spec)
    everything = tuple(Step(s, o, t) for s, o, t in spec.transitions())
    todo = {s: [(o, t) for o, t in machine.rows[s]] for s in machine.rows if s in machine.reachable}
    inner = {s: [(o, t) for o, t in row if t in machine.rows] for s, row in todo.items()}
    exits = {s: [(o, t) for o, t in row if t not in machine.rows] for s, row in todo.items()}
    left = {"inner": sum(map(len, inner.values())), "exits": sum(map(len, exits.values()))}
    runs = []
    while left["inner"] or left["exits"]:
        steps, stop = _one_run(machine, inner, exits, left)
        runs.append(Run(tuple(steps), stop))
    uncoverable = tuple(step for step in everything if step.state not in machine.reachable)
    return Cover(tuple(runs), everything, uncoverable)


def _one_run(machine, inner, exits, left) -> tuple:
    """``(steps, stop)``: the run's transitions, and the state it is preempted in (or None)."""
    steps: list = []
    here = machine.initial
    while True:
        if inner.get(here):
            row = inner[here]
            pick = next((i for i, (_, t) in enumerate(row) if t == here), 0)  # retries first
            outcome, target = row.pop(pick)
            left["inner"] -= 1
            steps.append(Step(here, outcome, target))
            here = target
            continue
        path = machine.nearest(here, lambda s: bool(inner.get(s)), "inner") if left["inner"] else None
        if path is None:
            ending = _finish(machine, here, exits, left)
            return (steps, here) if ending is None else (steps + ending, None)
        steps += machine.walk(path)
        here = path[-1]


def _finish(machine, here, exits, left) -> list | None:
    """End the run: the nearest untaken transition into an outcome, else the shortest way out.

    None when no outcome can be reached from ``here``: the run is preempted there.
    """
    path = machine.nearest(here, lambda s: bool(exits.get(s)), "exits") if left["exits"] else None
    if path is None:
        path = machine.nearest(here, lambda s: any(t not in machine.rows for _, t in machine.rows[s]), "ways out")
        if path is None:
            return None
        last = path[-1]
        outcome, target = next((o, t) for o, t in machine.rows[last] if t not in machine.rows)
    else:
        last = path[-1]
        outcome, target = exits[last].pop(0)
        left["exits"] -= 1
    return machine.walk(path) + [Step(last, outcome, target)]


def outcome_runs(spec) -> dict:
    """Declared outcome -> a shortest run ending with it (outcomes no reachable state leads to are left out)."""
    import networkx as nx  # type: ignore[import-untyped]

    machine = _Machine(spec)
    if machine.initial is None:
        return {}
    paths = nx.single_source_shortest_path(machine.graph, machine.initial)
    best: dict = {}
    for state, outcome, target in spec.transitions():
        if target in machine.outcomes and target not in machine.rows and state in paths:
            path = paths[state]
            if target not in best or len(path) < len(best[target][0]):
                best[target] = (path, Step(state, outcome, target))
    return {
        outcome: Run(tuple(machine.walk(best[outcome][0]) + [best[outcome][1]]))
        for outcome in dict.fromkeys(spec.outcomes)
        if outcome in best
    }


def lower_bounds(spec) -> dict:
    """Lower bounds on the total length of any covering suite.

    ``transitions``: each coverable transition is one step at least. ``exits``: each
    run ends with exactly one transition into an outcome, so each of those needs its
    own run, at least as long as the shortest way to its state plus one.
    """
    import networkx as nx  # type: ignore[import-untyped]

    machine = _Machine(spec)
    if machine.initial is None:
        return {"transitions": 0, "exits": 0}
    dist = nx.single_source_shortest_path_length(machine.graph, machine.initial)
    coverable = [(s, t) for s, _, t in spec.transitions() if s in dist]
    exits = sum(dist[s] + 1 for s, t in coverable if t not in machine.rows)
    return {"transitions": len(coverable), "exits": exits}
