"""Choosing how Graphviz lays a diagram out, by its size.

Plain ``dot`` draws small machines best but its crossing minimisation and network
simplex grow steeply: a 100-state chain with retries and back edges took minutes. So:

- ``dot``: up to :data:`PLAIN_EDGES` edges, as in every picture so far;
- ``dot-fast``: ``dot`` with straight edges and bounded crossing minimisation and network
  simplex (``splines=line``, ``mclimit``, ``nslimit``), up to :data:`FAST_EDGES` edges;
- ``sfdp``: the multiscale force-directed engine, with overlapping nodes pushed apart.

Above plain ``dot``, an outcome reached from many states (the usual ``FAILED``) is drawn
once per edge into it, next to its source: a single node would pull every state into a
star and make a long fan of edges. The copies keep the outcome's look and name; their
ids are ``<id>-copy<N>`` and their class is the outcome's id.

The choice is written into the DOT text (``layout=sfdp`` and the options), so the file
renders the same way with any Graphviz command.
"""

from __future__ import annotations

from typing import NamedTuple

from smdl.generate.diagram import graph as g

ENGINES = ("auto", "dot", "dot-fast", "sfdp")
PLAIN_EDGES = 150  # edges up to which plain `dot` stays fast (about a 40-state ROPOD-shaped chain)
FAST_EDGES = 300  # edges up to which bounded `dot` is used (longer chains make very wide pictures)
HUB_EDGES = 3  # an outcome with more incoming edges than this is drawn once per edge (not with plain `dot`)

_ATTRS = {
    "dot": (),
    "dot-fast": (("splines", "line"), ("mclimit", "0.1"), ("nslimit", "1"), ("nslimit1", "1")),
    "sfdp": (("layout", "sfdp"), ("overlap", "prism"), ("splines", "line"), ("K", "0.6"), ("dpi", "72")),
}


class Layout(NamedTuple):
    name: str  # one of ENGINES but "auto"
    attrs: tuple  # graph attributes, as (name, value) pairs
    split_hubs: bool


def choose(graph, engine: str = "auto") -> Layout:
    """The layout for ``graph``: ``engine``, or by its number of edges when ``auto``."""
    if engine not in ENGINES:
        raise ValueError(f"unknown layout engine `{engine}`; choose one of {', '.join(ENGINES)}")
    if engine == "auto":
        edges = len(graph.edges)
        engine = "dot" if edges <= PLAIN_EDGES else "dot-fast" if edges <= FAST_EDGES else "sfdp"
    return Layout(engine, _ATTRS[engine], engine != "dot")


def arrange(graph, engine: str = "auto"):
    """``(graph, layout)``: the graph as it is drawn (hub outcomes split when the layout says so)."""
    layout = choose(graph, engine)
    return (split_hubs(graph) if layout.split_hubs else graph), layout


def split_hubs(graph, limit: int = HUB_EDGES):
    """``graph`` with each outcome of more than ``limit`` incoming edges drawn once per edge."""
    incoming: dict = {}
    for edge in graph.edges:
        incoming[edge.target] = incoming.get(edge.target, 0) + 1
    hubs = {node.id: node for node in graph.nodes if node.kind == g.OUTCOME and incoming.get(node.id, 0) > limit}
    if not hubs:
        return graph
    nodes = [node for node in graph.nodes if node.id not in hubs]
    edges = []
    copies: dict = {}
    for edge in graph.edges:
        hub = hubs.get(edge.target)
        if hub is None:
            edges.append(edge)
            continue
        number = copies[hub.id] = copies.get(hub.id, 0) + 1
        copy_id = f"{hub.id}_{number}"
        nodes.append(g.Node(copy_id, hub.name, hub.kind, hub.marks, hub.path, number))
        edges.append(g.Edge(edge.source, copy_id, edge.labels, edge.marks, edge.note))
    return graph._replace(nodes=tuple(nodes), edges=tuple(edges))
