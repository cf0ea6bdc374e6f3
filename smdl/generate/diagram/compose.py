"""The intermediate graph every diagram renderer draws: nodes, clusters, merged edges, lint marks.

One builder for every spec: a flat machine is a tree of one machine of leaves, drawn as
its states, then its outcomes, then the undefined targets its transitions name. A
``machine`` state becomes a :class:`Cluster` holding its machine's states and one small
exit node per outcome; the parent's transitions leave from the exit nodes, and edges
into the composite go to its inner initial state (``lhead`` names the cluster), so a
composite is never also a node. A concurrence becomes a dashed cluster: a fork bar, one
node (or sub-cluster) per branch, and an outcome map node with one port per outcome,
from which the parent's transitions leave. Composites deeper than ``depth`` are single
nodes (kind :data:`COLLAPSED`) whose outcomes are plain edges.

Node ids stay generated; stable ids are qualified by the path of states from the root
(``state-PICK.GRASP``, ``outcome-PICK.PICKED``), see :func:`smdl.generate.diagram.graph.stable_id`.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import NamedTuple

from smdl.generate.diagram import graph as g
from smdl.generate.diagram.compose_lint import findings
from smdl.language.model import CONCURRENCE, MACHINE
from smdl.rules import diagnostics as d

FORK = "fork"  # the fork bar of a concurrence
OUTCOME_MAP = "outcome_map"  # the record node listing a concurrence's outcome map
COLLAPSED = "composite"  # a composite drawn as one box (deeper than --depth)
EMPTY = "empty"  # a placeholder inside the cluster of a machine with nothing to draw

MACHINE_CLUSTER = "machine"
CONCURRENCE_CLUSTER = "concurrence"


class Cluster(NamedTuple):
    name: str  # the DOT subgraph name, `cluster_<escaped path>`
    kind: str  # MACHINE_CLUSTER or CONCURRENCE_CLUSTER
    path: tuple  # the composite state's path from the root (its name last)
    label: str
    items: tuple  # Node and Cluster, in drawing order
    marks: frozenset = frozenset()
    preempt: bool = False
    start: tuple = ()  # the states marked initial directly inside: node ids or cluster names

    @property
    def stable_id(self) -> str:
        return g.stable_id(g.STATE, self.path)


class DiagramGraph(NamedTuple):
    sm_id: str
    items: tuple  # top-level Node and Cluster
    edges: tuple
    rankdir: str = "LR"
    legend: tuple = ()  # the lint marks present, as (mark, text)
    marks: frozenset = frozenset()  # marks of the whole machine (NO_INITIAL)

    @property
    def nodes(self) -> tuple:
        """Every node, clusters opened, in drawing order."""
        return tuple(walk_nodes(self.items))

    @property
    def composed(self) -> bool:
        """Whether a composite state is drawn, as a cluster or a box (layouts then use `dot` and `compound`)."""
        return any(isinstance(item, Cluster) or item.kind == COLLAPSED for item in self.items)


def walk_nodes(items):
    for item in items:
        if isinstance(item, Cluster):
            yield from walk_nodes(item.items)
        else:
            yield item


def walk_clusters(items):
    for item in items:
        if isinstance(item, Cluster):
            yield item
            yield from walk_clusters(item.items)


class _Body(NamedTuple):
    """How a drawn state is entered and left."""

    entry: str  # node id an edge into the state goes to
    lhead: str  # cluster it enters ("" for a node)
    exits: dict  # outcome -> (node id, port)
    fallback: tuple  # (node id, port) for an outcome without its own exit


def reference_label(state) -> str:
    """``pick.toml``, ``#place``, ``inline`` or ``concurrence``: what a composite runs."""
    if state.kind == CONCURRENCE:
        return "concurrence"
    return state.reference if state.reference is not None else "inline"


def cluster_name(path) -> str:
    return "cluster_" + ".".join(g.id_part(part) for part in path)


def build(spec, results=(), lint: bool = True, rankdir: str = "LR", depth: int | None = None,
          opened=None) -> DiagramGraph:
    """The graph of ``spec``; ``results`` are the validation results of its files, the root's first.

    With ``lint``, their findings mark states, outcomes and edges (see
    :func:`smdl.generate.diagram.compose_lint.findings`). ``opened`` (a set of state paths, as
    tuples) draws only those composites open and every other one as a single box: the
    monitor's page opens a nested machine when it is clicked.
    """
    found = findings(spec, results) if lint else {}
    if lint:
        _mark_cut_off(spec, found)
    builder = _Builder(found, lint, depth, None if opened is None else frozenset(map(tuple, opened)))
    success = set(spec.default_success_outcomes())
    outcome_nodes = []
    names: dict = {}
    for outcome in dict.fromkeys(spec.outcomes):
        if outcome in spec.descriptions or outcome in spec.listed:
            continue  # a name both a state and an outcome (SM109) is drawn once, as the state
        marks = set(found.get((g.OUTCOME, (outcome,)), ()))
        if outcome in success:
            marks.add(g.SUCCESS)
        node = g.Node(builder.new_id("o"), outcome, g.OUTCOME, frozenset(marks))
        names[outcome] = (node.id, "")
        outcome_nodes.append(node)
    items, missing, initials = builder.machine(spec, (), names)
    items = [*items, *outcome_nodes, *missing]
    edges = builder.start_edges(initials)
    if initials:
        items.insert(0, g.Node("start", "", g.START))
    edges.extend(builder.edges())
    machine_marks = frozenset(found.get((d.INITIALS, ()), ()))
    if rankdir == "auto":
        from smdl.generate.diagram.layout import direction

        rankdir = direction([n.id for n in walk_nodes(items)], [(e.source, e.target) for e in edges])
    graph = DiagramGraph(spec.sm_id, tuple(items), tuple(edges), rankdir, (), machine_marks)
    if lint:
        present = set(machine_marks)
        for item in (*graph.nodes, *graph.edges, *walk_clusters(graph.items)):
            present.update(item.marks)
        graph = graph._replace(legend=tuple((mark, g.LEGEND[mark]) for mark in g.LINT_MARKS if mark in present))
    return graph


def _mark_cut_off(spec, found) -> None:
    """Mark what each SM101 cuts off in its machine, as its message names it (see graph._mark_cut_off)."""
    from smdl.checks.graph import GraphFacts
    from smdl.generate.diagram.compose_lint import CUT

    for path in [key[1] for key in found if key[0] == CUT]:
        machine = spec
        for name in path:
            state = machine.descriptions.get(name) if machine is not None else None
            machine = state.machine if state is not None and state.kind == MACHINE else None
        if machine is None:
            continue
        states, outcomes = GraphFacts(machine).cut.hidden
        for state in states:
            found.setdefault((g.STATE, path + (state,)), set()).add(g.CUT_OFF)
        for outcome in outcomes:
            found.setdefault((g.OUTCOME, path + (outcome,)), set()).add(g.CUT_OFF)


class _Builder:
    def __init__(self, found, lint, depth, opened=None):
        self.found = found
        self.lint = lint
        self.depth = depth
        self.opened = opened
        self.counts: dict = {}
        self.merged: dict = {}  # ((tail, port), head, lhead) -> [labels]
        self.edge_marks: dict = {}

    def new_id(self, prefix: str) -> str:
        number = self.counts.get(prefix, 0)
        self.counts[prefix] = number + 1
        return f"{prefix}{number}"

    def marks(self, kind, path) -> set:
        return set(self.found.get((kind, path), ()))

    def edge(self, tail, head, label=None, lhead="", marks=()):
        key = (tail, head, lhead)
        labels = self.merged.get(key)
        if labels is None:
            labels = self.merged[key] = []
        if label is not None:
            labels.append(label)
        if marks:
            self.edge_marks.setdefault(key, set()).update(marks)

    def edges(self) -> list:
        marks = self.edge_marks
        return [
            g.Edge(tail, head, tuple(labels), frozenset(marks[key]) if key in marks else g._NONE, "", lhead, port)
            for key, labels in self.merged.items()
            for (tail, port), head, lhead in (key,)
        ]

    def start_edges(self, initials) -> list:
        edges = []
        for number, (path, body) in enumerate(initials, 1):
            if g.SEVERAL_INITIAL in self.found.get((d.INITIALS, path), ()):
                note = f"initial {number} of {len(initials)} (SM103)"
                edges.append(g.Edge("start", body.entry, (), frozenset([g.SEVERAL_INITIAL]), note, body.lhead))
            else:
                edges.append(g.Edge("start", body.entry, (), g._NONE, "", body.lhead))
        return edges

    def machine(self, spec, path, outcomes):
        """``(items, missing target nodes, [(state path, body) of each initial state])``.

        ``outcomes``: outcome -> exit.
        """
        items: list = []
        missing_nodes: list = []
        bodies: dict = {}
        initials = []
        described = spec.descriptions
        for name in dict.fromkeys([*described, *spec.states]):
            state = described.get(name)
            body, drawn = self.state(state, name, path + (name,))
            bodies[name] = body
            items.extend(drawn)
            if state is not None and state.initial:
                initials.append((path + (name,), body))
        missing: dict = {}
        found = self.found
        for source, outcome, target in spec.transitions():
            body = bodies[source]
            tail = body.exits.get(outcome, body.fallback)
            marks: set | frozenset = g._NONE
            if found:  # a transition's own marks, and those of its greyed source
                marks = found.get((d.TRANSITION, path + (source, outcome)), g._NONE)
                greyed = g.GREYED.intersection(found.get((g.STATE, path + (source,)), ()))
                if greyed:
                    marks = {*marks, *greyed}
            if target in bodies:
                self.edge(tail, bodies[target].entry, outcome, bodies[target].lhead, marks)
            elif target in outcomes:
                self.edge(tail, outcomes[target][0], outcome, "", marks)
            else:
                if target not in missing:
                    node = g.Node(self.new_id("m"), target, g.MISSING, frozenset([g.UNDEFINED]) if self.lint else g._NONE, path)
                    missing[target] = node.id
                    missing_nodes.append(node)
                self.edge(tail, missing[target], outcome, "", marks)
        return items, missing_nodes, initials

    def state(self, state, name, path):
        """``(body, items)`` of one state (or branch) at ``path``."""
        found = self.found.get((g.STATE, path))
        if found is None and state is not None and not state.initial and state.kind not in (MACHINE, CONCURRENCE):
            node = g.Node(self.new_id("s"), name, g.STATE, g._NONE, path[:-1])  # a plain leaf: the usual case
            return _Body(node.id, "", _NO_EXITS, (node.id, "")), [node]
        marks = set(found or ())
        if state is not None and state.initial:
            marks.add(g.INITIAL)
        if state is None or state.kind not in (MACHINE, CONCURRENCE):
            if self.lint and state is None:
                marks.add(g.UNDESCRIBED)
            node = g.Node(self.new_id("s"), name, g.STATE, frozenset(marks), path[:-1])
            return _Body(node.id, "", _NO_EXITS, (node.id, "")), [node]
        if (self.depth is not None and len(path) > self.depth) or (state.kind == MACHINE and state.machine is None) \
                or (self.opened is not None and path not in self.opened):
            label = f"{name}\n{reference_label(state)}"
            node = g.Node(self.new_id("s"), name, COLLAPSED, frozenset(marks), path[:-1], label=label)
            return _Body(node.id, "", _NO_EXITS, (node.id, "")), [node]
        if state.kind == MACHINE:
            return self.nested(state, path, marks)
        return self.concurrence(state, path, marks)

    def nested(self, state, path, marks):
        sub = state.machine
        exits: dict = {}
        exit_nodes = []
        declared = set(sub.success_outcomes or (() if "DONE" not in sub.outcomes else ("DONE",)))
        for outcome in dict.fromkeys([*sub.outcomes, *state.transitions]):
            if outcome in sub.descriptions:
                continue
            exit_marks = self.marks(g.OUTCOME, path + (outcome,))
            if outcome in declared:
                exit_marks.add(g.SUCCESS)
            node = g.Node(self.new_id("x"), outcome, g.OUTCOME, frozenset(exit_marks), path)
            exits[outcome] = (node.id, "")
            exit_nodes.append(node)
        items, missing, initials = self.machine(sub, path, exits)
        items.extend(exit_nodes)
        items.extend(missing)
        if not items:
            items.append(g.Node(self.new_id("e"), "(empty)", EMPTY, g._NONE, path))
        name = cluster_name(path)
        inner = initials[0][1] if initials else _Body(_first_node(items), "", {}, ("", ""))
        start = tuple(body.lhead or body.entry for _, body in initials)
        cluster = Cluster(name, MACHINE_CLUSTER, path, f"{path[-1]} — {reference_label(state)}", tuple(items), frozenset(marks), False, start)
        fallback = (exit_nodes[0].id, "") if exit_nodes else (inner.entry, "")
        return _Body(inner.entry, name, exits, fallback), [cluster]

    def concurrence(self, state, path, marks):
        spec = state.concurrence
        fork = g.Node(self.new_id("f"), path[-1], FORK, g._NONE, path[:-1])
        rows, exits = _rows(spec)
        record = g.Node(self.new_id("r"), path[-1], OUTCOME_MAP, g._NONE, path[:-1], rows=rows)
        exits = {outcome: (record.id, port) for outcome, port in exits.items()}
        items: list = [fork]
        for branch_name, branch in spec.branches.items():
            body, drawn = self.state(branch, branch_name, path + (branch_name,))
            items.extend(drawn)
            self.edge((fork.id, ""), body.entry, None, body.lhead)
            tails = list(dict.fromkeys(body.exits.values())) or [body.fallback]
            for tail in tails:
                self.edge(tail, record.id)
        items.append(record)
        label = f"{path[-1]} — concurrence" + (", first decision preempts" if spec.preempt == "on_decision" else "")
        name = cluster_name(path)
        cluster = Cluster(name, CONCURRENCE_CLUSTER, path, label, tuple(items), frozenset(marks), spec.preempt == "on_decision")
        return _Body(fork.id, name, exits, (record.id, "")), [cluster]


_NO_EXITS: Mapping = MappingProxyType({})  # a node's body: every outcome leaves the node itself


def _first_node(items) -> str:
    return next(walk_nodes(items)).id


def _rows(spec):
    """``(rows, exits)``: one ``(port, text)`` per outcome map entry and the default; outcome -> port."""
    rows = []
    exits: dict = {}
    for number, (outcome, entry) in enumerate(spec.outcome_map.items()):
        port = f"p{number}"
        exits.setdefault(outcome, port)
        conditions = [_condition(spec, outcome, branch, values) for branch, values in entry.items()]
        rows.append((port, f"{outcome} ← {' ∧ '.join(conditions)}"))
    port = f"p{len(rows)}"
    exits.setdefault(spec.default_outcome, port)
    rows.append((port, f"else → {spec.default_outcome}"))
    return tuple(rows), exits


def _condition(spec, outcome, branch, values) -> str:
    if (outcome, branch) in spec.singles and len(values) == 1:
        return f"{branch}={values[0]}"
    return f"{branch}∈{{{', '.join(values)}}}"
