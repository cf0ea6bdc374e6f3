"""Graphviz DOT from the intermediate graph, through ``templates/diagram.dot.j2``.

Styles live in one table here (colours stay consistent across node kinds and marks);
the template only lays out the statements.
"""

from __future__ import annotations

import functools

from smdl.generate.diagram import graph as g
from smdl.generate.diagram.text import dot_html, dot_id, dot_string

COLORS = {
    "state_fill": "#eaf1fb",
    "state_line": "#3d6a9e",
    "text": "#1c2733",
    "edge": "#5b6775",
    "edge_text": "#2f3a45",
    "success_fill": "#e2f3df",
    "success_line": "#2e7d32",
    "outcome_fill": "#fbeedd",
    "outcome_line": "#b26a00",
    "grey_fill": "#f3f3f3",
    "grey": "#9a9a9a",
    "red_fill": "#fde4e2",
    "red": "#c62828",
    "dark_red": "#8e1b1b",
}

_LEGEND_STYLE = {
    g.UNREACHABLE: ("grey", "dashed grey"),
    g.TRAP: ("red", "red"),
    g.UNDEFINED: ("red", "red dangling edge"),
    g.UNDESCRIBED: ("red", "dashed red"),
    g.SEVERAL_INITIAL: ("red", "red start arrows"),
    g.NO_INITIAL: ("red", "no start arrow"),
}


def render_dot(graph, engine: str = "auto") -> str:
    """The DOT text of ``graph`` (deterministic: same graph, same text).

    ``engine`` picks the layout (see :mod:`smdl.generate.diagram.layout`); it is written into the
    text, so any Graphviz command renders the file the same way.
    """
    from smdl.generate.diagram.layout import arrange
    from smdl.generate.templating import render

    graph, layout = arrange(graph, engine)
    nodes = _node_lines(graph.nodes)
    edges = [_edge_line(e) for e in graph.edges]
    return render(
        "diagram.dot.j2",
        name=dot_id(graph.sm_id or "machine"),
        rankdir=graph.rankdir,
        layout="".join(f", {key}={_q(value)}" for key, value in layout.attrs),
        label=_label(graph),
        colors=COLORS,
        nodes=nodes,
        sinks=[node.id for node in graph.nodes if node.kind == g.OUTCOME and not node.copy],
        edges=edges,
    )


def _node_lines(nodes) -> list:
    """One statement per node; stable ids are id-safe, so they need no escaping.

    The copies of an outcome (big layouts) share their attributes, computed once.
    """
    lines = []
    copies: dict = {}
    for node in nodes:
        if not node.copy:
            lines.append(f'{node.id} [{_node_attrs(node)}, id="{node.stable_id}"];')
            continue
        key = (node.kind, node.name, node.path, node.marks)
        shared = copies.get(key)
        if shared is None:
            shared = copies[key] = (_node_attrs(node), node.css_class)
        attrs, base = shared
        lines.append(f'{node.id} [{attrs}, id="{base}-copy{node.copy}", class="{base}"];')
    return lines


def _attrs(pairs) -> str:
    return ", ".join(f"{key}={value}" for key, value in pairs)


def _q(text: str) -> str:
    return f'"{text}"'


def _node_attrs(node) -> str:
    return _attrs(_node_pairs(node))


def _node_pairs(node) -> list:
    """The attributes of a node as ``(name, value)`` pairs, each name once."""
    c = COLORS
    marks = node.marks
    if node.kind == g.STATE and not marks:
        return [("label", dot_string(node.name))]
    if node.kind == g.START:
        return [("shape", "point"), ("width", "0.16"), ("style", "filled"), ("fillcolor", _q(c["state_line"])), ("color", _q(c["state_line"])), ("label", '""')]
    label = node.label or node.name
    if g.UNDEFINED in marks:
        label += "\n(undefined)"
    elif g.UNDESCRIBED in marks:
        label += "\n(not described)"
    pairs = [("label", dot_string(label))]
    if node.kind == g.OUTCOME:
        fill, line = ("success_fill", "success_line") if g.SUCCESS in marks else ("outcome_fill", "outcome_line")
        pairs += [("shape", "ellipse"), ("peripheries", "2"), ("style", "filled"), ("fillcolor", _q(c[fill])), ("color", _q(c[line]))]
    if g.INITIAL in marks:
        pairs.append(("penwidth", "2.4"))
    if g.TRAP in marks:
        pairs += [("fillcolor", _q(c["red_fill"])), ("color", _q(c["red"])), ("fontcolor", _q(c["dark_red"])), ("penwidth", "2")]
    elif g.UNREACHABLE in marks:
        style = "dashed,filled" if node.kind == g.OUTCOME else "rounded,dashed,filled"
        pairs += [("style", _q(style)), ("fillcolor", _q(c["grey_fill"])), ("color", _q(c["grey"])), ("fontcolor", _q(c["grey"]))]
    if marks & {g.UNDEFINED, g.UNDESCRIBED}:
        pairs += [("style", _q("rounded,dashed,filled")), ("fillcolor", _q("#ffffff")), ("color", _q(c["red"])), ("fontcolor", _q(c["red"]))]
    return _last_wins(pairs)


def _last_wins(pairs):
    merged = {}
    for key, value in pairs:
        merged[key] = value
    return list(merged.items())


def _edge_line(edge) -> str:
    attrs = _edge_attrs(edge.source == "start", edge.note or edge.labels, edge.marks)
    return f"{edge.source} -> {edge.target} [{attrs}];" if attrs else f"{edge.source} -> {edge.target};"


@functools.lru_cache(maxsize=4096)
def _edge_attrs(start: bool, labels: tuple, marks: frozenset) -> str:
    """Attributes of an edge; cached, as the same outcome names label many edges.

    ``labels`` is the tuple of outcome names, or the edge's lint note as one string.
    """
    c = COLORS
    pairs = []
    if labels:
        pairs.append(("label", dot_string(labels if isinstance(labels, str) else "\n".join(labels))))
    if start:
        pairs += [("color", _q(c["state_line"])), ("penwidth", "1.4")]
    if marks & {g.UNDEFINED, g.SEVERAL_INITIAL}:
        pairs += [("color", _q(c["red"])), ("fontcolor", _q(c["red"])), ("penwidth", "1.6")]
    elif g.UNREACHABLE in marks:
        pairs += [("color", _q(c["grey"])), ("fontcolor", _q(c["grey"])), ("style", "dashed")]
    return _attrs(_last_wins(pairs))


def _label(graph) -> str:
    """The graph's HTML-like label: the machine's name, then the legend of lint marks."""
    rows = [f'<TR><TD ALIGN="LEFT"><B>{dot_html(graph.sm_id or "machine")}</B></TD></TR>']
    for mark, text in graph.legend:
        color, how = _LEGEND_STYLE[mark]
        rows.append(
            f'<TR><TD ALIGN="LEFT"><FONT COLOR="{COLORS[color]}" POINT-SIZE="10">{dot_html(how)}: {dot_html(text)}</FONT></TD></TR>'
        )
    return '<TABLE BORDER="0" CELLBORDER="0" CELLSPACING="1" CELLPADDING="1">' + "".join(rows) + "</TABLE>"
