"""Graphviz DOT of a composed machine (:mod:`smdl.generate.diagram.compose`): clusters, exits, outcome maps.

The flat renderer's styles and template are reused; this module only adds what nesting
needs: ``compound=true``, one ``subgraph cluster_...`` per expanded composite, small exit
nodes, fork bars, outcome map tables with one port per outcome, and ``lhead``/ports on
edges. Clusters need the ``dot`` engine, so ``sfdp`` falls back to bounded ``dot``.
"""

from __future__ import annotations

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram.dot import COLORS, _attrs, _edge_attrs, _label, _node_pairs, _q
from smdl.generate.diagram.layout import _ATTRS, ENGINES
from smdl.generate.diagram.text import dot_html, dot_id, dot_string

INDENT = "  "


def render_dot(graph, engine: str = "auto") -> str:
    """The DOT text of the composed ``graph`` (deterministic)."""
    from smdl.generate.templating import render

    if engine not in ENGINES:
        raise ValueError(f"unknown layout engine `{engine}`; choose one of {', '.join(ENGINES)}")
    edges = len(graph.edges)
    if engine == "sfdp" or (engine == "auto" and edges > 150):
        engine = "dot-fast"  # clusters are laid out by `dot` only
    attrs = (("compound", "true"), ("newrank", "true"), *_ATTRS["dot" if engine == "auto" else engine])
    lines: list = []
    _items(graph.items, lines, 0, graph.rankdir)
    return render(
        "diagram.dot.j2",
        name=dot_id(graph.sm_id or "machine"),
        rankdir=graph.rankdir,
        layout="".join(f", {key}={_q(value)}" for key, value in attrs),
        label=_label(graph),
        colors=COLORS,
        nodes=lines,
        sinks=[item.id for item in graph.items if isinstance(item, g.Node) and item.kind == g.OUTCOME],
        edges=[_edge_line(edge) for edge in graph.edges],
    )


def _items(items, lines, level, rankdir) -> None:
    pad = INDENT * level
    for item in items:
        if isinstance(item, c.Cluster):
            lines.append(f"{pad}subgraph {dot_id(item.name)} {{")
            lines.append(f"{pad}{INDENT}graph [{_cluster_attrs(item)}];")
            _items(item.items, lines, level + 1, rankdir)
            lines.append(f"{pad}}}")
        else:
            lines.append(f'{pad}{item.id} [{_node_attrs(item, rankdir)}, id="{_stable_id(item)}"];')


def _stable_id(node) -> str:
    if node.kind == c.COLLAPSED:
        return g.stable_id(g.STATE, (*node.path, node.name))
    return node.stable_id


def _cluster_attrs(cluster) -> str:
    k = COLORS
    concurrent = cluster.kind == c.CONCURRENCE_CLUSTER
    pairs = {
        "id": _q(cluster.stable_id),
        "label": dot_string(cluster.label),
        "style": _q("dashed,rounded,filled" if concurrent else "rounded,filled"),
        "fillcolor": _q("#fbfcfe" if concurrent else "#f4f8fd"),
        "color": _q(k["state_line"]),
        "fontcolor": _q(k["text"]),
        "fontsize": "11",
        "labeljust": "l",
        "penwidth": "1.2",
    }
    marks = cluster.marks
    if g.INITIAL in marks:
        pairs["penwidth"] = "2.4"
    if g.TRAP in marks:
        pairs.update(color=_q(k["red"]), fontcolor=_q(k["dark_red"]), fillcolor=_q(k["red_fill"]), penwidth="2")
    elif g.UNREACHABLE in marks:
        pairs.update(color=_q(k["grey"]), fontcolor=_q(k["grey"]), fillcolor=_q(k["grey_fill"]), style=_q("dashed,rounded,filled"))
    return _attrs(pairs.items())


def _node_attrs(node, rankdir) -> str:
    k = COLORS
    if node.kind == c.FORK:
        size = (("width", "0.09"), ("height", "0.6")) if rankdir == "LR" else (("width", "0.6"), ("height", "0.09"))
        return _attrs([("shape", "box"), ("style", "filled"), ("fillcolor", _q(k["text"])), ("color", _q(k["text"])), ("label", '""'), *size, ("fixedsize", "true")])
    if node.kind == c.OUTCOME_MAP:
        return _attrs([("shape", "plaintext"), ("style", '""'), ("margin", "0"), ("label", f"<{_map_table(node)}>")])
    if node.kind == c.EMPTY:
        return _attrs([("shape", "plaintext"), ("style", '""'), ("label", dot_string(node.name)), ("fontcolor", _q(k["grey"]))])
    pairs = dict(_node_pairs(node))
    if node.kind == g.OUTCOME and node.path:  # an exit node of a nested machine: small, single border
        pairs.update(peripheries="1", fontsize="9", height="0.3", margin=_q("0.05,0.02"))
    elif node.kind == c.COLLAPSED:
        pairs["peripheries"] = "2"
    return _attrs(pairs.items())


def _map_table(node) -> str:
    k = COLORS
    rows = "".join(f'<TR><TD PORT="{port}" ALIGN="LEFT">{dot_html(text)}</TD></TR>' for port, text in node.rows)
    return f'<TABLE BORDER="1" CELLBORDER="0" CELLSPACING="0" CELLPADDING="3" BGCOLOR="{k["outcome_fill"]}" COLOR="{k["outcome_line"]}">{rows}</TABLE>'


def _edge_line(edge) -> str:
    attrs = _edge_attrs(edge.source == "start", edge.note or edge.labels, edge.marks)
    if edge.lhead:
        attrs = f"{attrs}, lhead={dot_id(edge.lhead)}" if attrs else f"lhead={dot_id(edge.lhead)}"
    tail = f"{edge.source}:{edge.port}" if edge.port else edge.source
    return f"{tail} -> {edge.target} [{attrs}];" if attrs else f"{tail} -> {edge.target};"
