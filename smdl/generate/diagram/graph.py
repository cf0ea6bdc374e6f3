"""The intermediate graph every diagram renderer draws: nodes, merged edges, lint marks.

Extracted once from the model (and, for the lint overlay, the validator's findings), in
document order, so each renderer is a plain loop and every format shows the same thing.
Findings are read through their structured ``subject`` (which state, outcome or
transition they are about), never by decoding codes' key paths.

Two kinds of identifier: ``Node.id`` (``s0``, ``o0``, ``m0``) is generated, so no renderer
ever uses a user's name as syntax; ``Node.stable_id`` (``state-PICK``) is derived from the
name, escaped to id-safe characters, and written into DOT/SVG so that a page can find a
state without matching label text.
"""

from __future__ import annotations

from typing import NamedTuple

from smdl.rules import diagnostics as d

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
SEVERAL_INITIAL = "several_initial"  # SM103: every arrow from the start marker
NO_INITIAL = "no_initial"  # SM102: a mark of the whole graph (nothing to draw it on)

LEGEND = {
    UNREACHABLE: "unreachable (SM106, SM107)",
    TRAP: "no outcome reachable: trap (SM108)",
    UNDEFINED: "undefined target (SM101)",
    UNDESCRIBED: "state not described (SM104)",
    SEVERAL_INITIAL: "several initial states (SM103)",
    NO_INITIAL: "no initial state (SM102)",
}
LINT_MARKS = tuple(LEGEND)

_BY_CODE = {
    "SM101": UNDEFINED,
    "SM102": NO_INITIAL,
    "SM103": SEVERAL_INITIAL,
    "SM106": UNREACHABLE,
    "SM107": UNREACHABLE,
    "SM108": TRAP,
}

# Characters kept as they are in a stable id; every other one is written as `-HEX-`.
_ID_SAFE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_")


def id_part(name: str) -> str:
    """``name`` with every character outside ``[A-Za-z0-9_]`` written as ``-HEX-`` (injective).

    ``-`` is never kept, so it only opens and closes an escape: two different names never
    give the same text, and the result is a valid XML id, CSS identifier part and URL
    fragment.
    """
    if _ID_SAFE.issuperset(name):
        return name
    return "".join(ch if ch in _ID_SAFE else f"-{ord(ch):x}-" for ch in name)


def stable_id(kind: str, path) -> str:
    """The id a renderer writes for a node: ``state-PICK``, ``outcome-DONE``, ``missing-GO_HOME``.

    ``path`` is the tuple of names from the root machine down to the node (one name for a
    flat machine); parts are joined by ``.``, which :func:`id_part` never produces.
    """
    if kind == START:
        return "start"
    if len(path) == 1:
        return f"{kind}-{id_part(path[0])}"
    return f"{kind}-" + ".".join(id_part(part) for part in path)


class Node(NamedTuple):
    id: str
    name: str
    kind: str
    marks: frozenset = frozenset()
    path: tuple = ()  # names of the enclosing machines' states, for nested machines (empty: top level)
    copy: int = 0  # > 0: the N-th drawing of an outcome drawn once per incoming edge (smdl.generate.diagram.layout)
    label: str = ""  # the text drawn, when not the name (a collapsed composite); rows of an outcome map
    rows: tuple = ()  # an outcome map node (smdl.generate.diagram.compose): (port, text) per entry

    @property
    def stable_id(self) -> str:
        """Unique in a picture; a copy's is ``<outcome id>-copy<N>`` (never an id of a name: escapes are hex)."""
        base = stable_id(self.kind, (*self.path, self.name))
        return f"{base}-copy{self.copy}" if self.copy else base

    @property
    def css_class(self) -> str:
        """What every drawing of the same state or outcome shares: its id without the copy number."""
        return stable_id(self.kind, (*self.path, self.name))


class Edge(NamedTuple):
    source: str
    target: str
    labels: tuple  # outcome names, in document order
    marks: frozenset = frozenset()
    note: str = ""  # a lint note drawn on the edge instead of labels (an initial arrow of SM103)
    lhead: str = ""  # the cluster the edge enters (DOT `lhead`, composed machines)
    port: str = ""  # the port of the source node it leaves (an outcome map's entry)

    @property
    def loop(self) -> bool:
        return self.source == self.target


class DiagramGraph(NamedTuple):
    sm_id: str
    nodes: tuple
    edges: tuple
    rankdir: str = "LR"
    legend: tuple = ()  # the lint marks present, as (mark, text)
    marks: frozenset = frozenset()  # marks of the whole machine (NO_INITIAL)


def build(spec, diagnostics=(), lint: bool = True, rankdir: str = "LR") -> DiagramGraph:
    """The graph of ``spec``; with ``lint``, ``diagnostics`` mark states and edges."""
    found = _findings(diagnostics) if lint else {}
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
        marks.update(found.get((STATE, state), ()))
        if lint and state not in described:
            marks.add(UNDESCRIBED)
        nodes.append(Node(names.state(state), state, STATE, frozenset(marks)))
    success = set(spec.default_success_outcomes())
    for outcome in dict.fromkeys(spec.outcomes):
        if outcome in names.states:
            continue  # a name both a state and an outcome (SM109) is drawn once, as the state
        marks = set(found.get((OUTCOME, outcome), ()))
        if outcome in success:
            marks.add(SUCCESS)
        nodes.append(Node(names.outcome(outcome), outcome, OUTCOME, frozenset(marks)))
    edges = _edges(spec, names, nodes, found, lint)
    if start:
        nodes.insert(0, Node("start", "", START))
        edges[:0] = _start_edges(start, names, found)
    machine_marks = frozenset(found.get((d.INITIALS,), ()))
    legend = _legend(nodes, edges, machine_marks) if lint else ()
    return DiagramGraph(spec.sm_id, tuple(nodes), tuple(edges), rankdir, legend, machine_marks)


def _start_edges(start, names, found) -> list:
    """The arrows from the start marker; with several initial states (SM103) each is marked and numbered."""
    edges = []
    for number, state in enumerate(start, 1):
        if SEVERAL_INITIAL in found.get((d.INITIALS, state), ()):
            note = f"initial {number} of {len(start)} (SM103)"
            edges.append(Edge("start", names.states[state], (), frozenset([SEVERAL_INITIAL]), note))
        else:
            edges.append(Edge("start", names.states[state], ()))
    return edges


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
            edge_marks = set(found.get((d.TRANSITION, source, outcome), ()))
            if UNREACHABLE in found.get((STATE, source), ()):
                edge_marks.add(UNREACHABLE)
            if edge_marks:
                marks.setdefault(key, set()).update(edge_marks)
    return [Edge(s, t, tuple(labels), frozenset(marks[(s, t)]) if (s, t) in marks else _NONE) for (s, t), labels in merged.items()]


_NONE: frozenset = frozenset()


def _legend(nodes, edges, machine_marks) -> tuple:
    present = set(machine_marks)
    for item in (*nodes, *edges):
        present.update(item.marks)
    return tuple((mark, LEGEND[mark]) for mark in LINT_MARKS if mark in present)


def _findings(diagnostics) -> dict:
    """Lint marks keyed by their finding's subject.

    Keys: ``("state", NAME)``, ``("outcome", NAME)``, ``("transition", STATE, OUTCOME)``,
    ``("initial", NAME)`` for each state of an SM103, ``("initial",)`` for SM102.
    """
    found: dict = {}
    for diagnostic in diagnostics:
        mark = _BY_CODE.get(diagnostic.code)
        subject = diagnostic.subject
        if mark is None or not subject:
            continue
        kind = subject[0]
        if kind in (d.STATE, d.OUTCOME) and len(subject) == 2:
            keys = [subject]
        elif kind == d.TRANSITION and len(subject) >= 3:
            keys = [subject[:3]]
        elif kind == d.INITIALS:
            keys = [(kind, state) for state in subject[1:]] or [(kind,)]
        else:
            continue
        for key in keys:
            found.setdefault(key, set()).add(mark)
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
