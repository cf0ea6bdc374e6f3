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

The direction (``--rankdir auto``, the command's default) goes by the graph's shape
(:func:`direction`): left to right, unless the machine is a long chain, which drawn left to
right is a strip many times wider than high (store_groceries, 21 states: 5,482 x 1,511 px);
then top to bottom.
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
    """The layout for ``graph``: ``engine``, or by its number of edges when ``auto``.

    Clusters are laid out by ``dot`` only: a graph that draws composite states gets
    ``compound`` (edges end at a cluster's border) and ``newrank``, ``sfdp`` and big
    sizes fall back to bounded ``dot``, and hubs stay single nodes.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown layout engine `{engine}`; choose one of {', '.join(ENGINES)}")
    edges = len(graph.edges)
    if graph.composed:
        if engine == "sfdp" or (engine == "auto" and edges > PLAIN_EDGES):
            engine = "dot-fast"
        elif engine == "auto":
            engine = "dot"
        return Layout(engine, (("compound", "true"), ("newrank", "true"), *_ATTRS[engine]), False)
    if engine == "auto":
        engine = "dot" if edges <= PLAIN_EDGES else "dot-fast" if edges <= FAST_EDGES else "sfdp"
    return Layout(engine, _ATTRS[engine], engine != "dot")


def arrange(graph, engine: str = "auto"):
    """``(graph, layout)``: the graph as it is drawn (hub outcomes split when the layout says so)."""
    layout = choose(graph, engine)
    return (split_hubs(graph) if layout.split_hubs else graph), layout


def split_hubs(graph, limit: int = HUB_EDGES):
    """``graph`` with each top-level outcome of more than ``limit`` incoming edges drawn once per edge."""
    incoming: dict = {}
    for edge in graph.edges:
        incoming[edge.target] = incoming.get(edge.target, 0) + 1
    hubs = {
        item.id: item
        for item in graph.items
        if isinstance(item, g.Node) and item.kind == g.OUTCOME and incoming.get(item.id, 0) > limit
    }
    if not hubs:
        return graph
    items = [item for item in graph.items if not (isinstance(item, g.Node) and item.id in hubs)]
    edges = []
    copies: dict = {}
    for edge in graph.edges:
        hub = hubs.get(edge.target)
        if hub is None:
            edges.append(edge)
            continue
        number = copies[hub.id] = copies.get(hub.id, 0) + 1
        copy_id = f"{hub.id}_{number}"
        items.append(g.Node(copy_id, hub.name, hub.kind, hub.marks, hub.path, number))
        edges.append(g.Edge(edge.source, copy_id, edge.labels, edge.marks, edge.note, edge.lhead, edge.port))
    return graph._replace(items=tuple(items), edges=tuple(edges))


LONG_RANKS = 8  # more ranks than this, and more than twice as many as the widest rank holds: top to bottom
DIRECTIONS = ("auto", "LR", "TB")


def direction(nodes, edges) -> str:
    """``"LR"`` or ``"TB"`` for a graph of ``nodes`` (ids) and ``edges`` ((source, target) ids).

    Ranks are the breadth-first levels from the start marker (or from the first node), as
    Graphviz ranks a machine drawn from its initial state; nodes no level reaches form one more.
    A machine with more than :data:`LONG_RANKS` ranks, at least twice as many as its widest rank
    has nodes, is drawn top to bottom: left to right it would be a long, low strip.
    """
    nodes = list(nodes)
    if not nodes:
        return "LR"
    following: dict = {}
    for source, target in edges:
        if source != target:
            following.setdefault(source, []).append(target)
    first = "start" if "start" in following else nodes[0]
    level = {first: 0}
    queue = [first]
    for node in queue:
        for target in following.get(node, ()):
            if target not in level:
                level[target] = level[node] + 1
                queue.append(target)
    counts: dict = {}
    for node in nodes:
        rank = level.get(node, -1)
        counts[rank] = counts.get(rank, 0) + 1
    counts.pop(level.get("start", -2), None)  # the start dot is a rank of its own in both directions
    ranks = len(counts)
    widest = max(counts.values(), default=1)
    return "TB" if ranks > LONG_RANKS and ranks >= 2 * widest else "LR"
