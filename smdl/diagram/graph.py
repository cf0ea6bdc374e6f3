"""The intermediate graph every diagram renderer draws: nodes, merged edges, lint marks.

Extracted once from the model (and, for the lint overlay, the validator's findings), in
document order, so each renderer is a plain loop and every format shows the same thing.
Node ids are generated (``s0``, ``o0``, ``m0``), so no renderer ever uses a user's name
as an identifier: names appear only in labels, which each renderer escapes.
"""

from __future__ import annotations

from typing import NamedTuple

START = "start"  # the initial marker (a dot)
STATE = "state"
OUTCOME = "outcome"
MISSING = "missing"  # an undefined transition target

# Marks (the lint overlay); their order is the legend's.
INITIAL = "initial"
SUCCESS = "success"  # an outcome counted as success
UNREACHABLE = "unreachable"  # SM106 state, SM107 outcome, or an edge leaving an unreachable state
TRAP = "trap"  # SM108
UNDEFINED = "undefined"  # SM101: the edge and its dangling target
UNDESCRIBED = "undescribed"  # SM104: listed in `states`, no description

LEGEND = {
    UNREACHABLE: "unreachable (SM106, SM107)",
    TRAP: "no outcome reachable: trap (SM108)",
    UNDEFINED: "undefined target (SM101)",
    UNDESCRIBED: "state not described (SM104)",
}
LINT_MARKS = tuple(LEGEND)


class Node(NamedTuple):
    id: str
    name: str
    kind: str
    marks: frozenset = frozenset()


class Edge(NamedTuple):
    source: str
    target: str
    labels: tuple  # outcome names, in document order
    marks: frozenset = frozenset()

    @property
    def loop(self) -> bool:
        return self.source == self.target


class DiagramGraph(NamedTuple):
    sm_id: str
    nodes: tuple
    edges: tuple
    rankdir: str = "LR"
    legend: tuple = ()  # the lint marks present, as (mark, text)


def build(spec, diagnostics=(), lint: bool = True, rankdir: str = "LR") -> DiagramGraph:
    """The graph of ``spec``; with ``lint``, ``diagnostics`` mark states and edges."""
    found = _findings(diagnostics, spec.outcomes) if lint else {}
    names = _Names()
    nodes = []
    start = []
    described = spec.descriptions
    state_names = list(dict.fromkeys([*described, *spec.states]))
    for state in state_names:
        marks = set()
        if state in described and described[state].initial:
            marks.add(INITIAL)
            start.append(state)
        marks.update(found.get(("state", state), ()))
        if lint and state not in described:
            marks.add(UNDESCRIBED)
        nodes.append(Node(names.state(state), state, STATE, frozenset(marks)))
    success = set(spec.default_success_outcomes())
    for outcome in dict.fromkeys(spec.outcomes):
        if outcome in names.states:
            continue  # a name both a state and an outcome (SM109) is drawn once, as the state
        marks = set(found.get(("outcome", outcome), ()))
        if outcome in success:
            marks.add(SUCCESS)
        nodes.append(Node(names.outcome(outcome), outcome, OUTCOME, frozenset(marks)))
    edges = _edges(spec, names, nodes, found, lint)
    if start:
        nodes.insert(0, Node("start", "", START))
        edges[:0] = [Edge("start", names.states[s], ()) for s in start]
    legend = _legend(nodes, edges) if lint else ()
    return DiagramGraph(spec.sm_id, tuple(nodes), tuple(edges), rankdir, legend)


def _edges(spec, names, nodes, found, lint) -> list:
    """One edge per (source, target) pair, labelled with every outcome leading there."""
    merged: dict = {}
    marks: dict = {}
    states = names.states
    for source, outcome, target in spec.transitions():
        target_id = names.target(target)
        if target_id is None:
            target_id = names.missing(target)
            nodes.append(Node(target_id, target, MISSING, frozenset([UNDEFINED]) if lint else _NONE))
        key = (states[source], target_id)
        labels = merged.get(key)
        if labels is None:
            merged[key] = [outcome]
        else:
            labels.append(outcome)
        if found:
            edge_marks = set(found.get(("edge", source, outcome), ()))
            if UNREACHABLE in found.get(("state", source), ()):
                edge_marks.add(UNREACHABLE)
            if edge_marks:
                marks.setdefault(key, set()).update(edge_marks)
    return [Edge(s, t, tuple(labels), frozenset(marks[(s, t)]) if (s, t) in marks else _NONE) for (s, t), labels in merged.items()]


_NONE: frozenset = frozenset()


def _legend(nodes, edges) -> tuple:
    present = set()
    for item in (*nodes, *edges):
        present.update(item.marks)
    return tuple((mark, LEGEND[mark]) for mark in LINT_MARKS if mark in present)


_BY_CODE = {"SM106": UNREACHABLE, "SM108": TRAP, "SM107": UNREACHABLE, "SM101": UNDEFINED}


def _findings(diagnostics, outcomes) -> dict:
    """Lint marks keyed by what they are about: ``("state", name)``, ``("outcome", name)``, ``("edge", state, outcome)``."""
    found: dict = {}
    for diagnostic in diagnostics:
        mark = _BY_CODE.get(diagnostic.code)
        key = diagnostic.key
        if mark is None:
            continue
        if diagnostic.code in ("SM106", "SM108") and len(key) == 2:
            found.setdefault(("state", key[1]), set()).add(mark)
        elif diagnostic.code == "SM101" and len(key) == 4:
            found.setdefault(("edge", key[1], key[3]), set()).add(mark)
        elif diagnostic.code == "SM107" and len(key) == 2 and isinstance(key[1], int) and key[1] < len(outcomes):
            found.setdefault(("outcome", outcomes[key[1]]), set()).add(mark)
    return found


class _Names:
    """Generated node ids for states, outcomes and missing targets."""

    def __init__(self):
        self.states: dict = {}
        self.outcomes: dict = {}
        self.missings: dict = {}

    def state(self, name) -> str:
        return self.states.setdefault(name, f"s{len(self.states)}")

    def outcome(self, name) -> str:
        return self.outcomes.setdefault(name, f"o{len(self.outcomes)}")

    def missing(self, name) -> str:
        return self.missings.setdefault(name, f"m{len(self.missings)}")

    def target(self, name):
        return self.states.get(name) or self.outcomes.get(name) or self.missings.get(name)
