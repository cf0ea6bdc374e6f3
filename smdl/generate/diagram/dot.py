"""Graphviz DOT from the intermediate graph, through ``templates/diagram.dot.j2``.

Styles live in one table here (colours stay consistent across node kinds and marks);
the template only lays out the statements. Nesting adds one ``subgraph cluster_...`` per
expanded composite, small exit nodes, fork bars, outcome map tables with one port per
outcome, and ``lhead``/ports on edges.
"""

from __future__ import annotations

import functools

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram.text import dot_html, dot_id, dot_string

INDENT = "  "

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
    "grey_text": "#5f5f5f",  # grey for text on white: 6.4:1 contrast (the legend)
    "red_fill": "#fde4e2",
    "red": "#c62828",
    "dark_red": "#8e1b1b",
}

# The legend's sample words are in the mark's colour (dark enough to read on white: at least
# 4.5:1, WCAG AA), its explanation in the text colour.
_LEGEND_STYLE = {
    g.UNREACHABLE: ("grey_text", "dashed grey"),
    g.CUT_OFF: ("grey_text", "dashed grey"),
    g.TRAP: ("red", "red"),
    g.UNDEFINED: ("red", "red dangling edge"),
    g.UNDESCRIBED: ("red", "dashed red"),
    g.SEVERAL_INITIAL: ("red", "red start arrows"),
    g.NO_INITIAL: ("red", "no start arrow"),
    g.UNTAKEN: ("grey_text", "dashed grey"),
}


def render_dot(graph, engine: str = "auto") -> str:
    """The DOT text of ``graph`` (deterministic: same graph, same text).

    ``engine`` picks the layout (see :mod:`smdl.generate.diagram.layout`); it is written into the
    text, so any Graphviz command renders the file the same way.
    """
    from smdl.generate.diagram.layout import arrange
    from smdl.generate.templating import render

    graph, layout = arrange(graph, engine)
    lines: list = []
    _items(graph.items, lines, "", graph.rankdir, {})
    return render(
        "diagram.dot.j2",
        name=dot_id(graph.sm_id or "machine"),
        rankdir=graph.rankdir,
        layout="".join(f", {key}={_q(value)}" for key, value in layout.attrs),
        label=_label(graph),
        colors=COLORS,
        nodes=lines,
        sinks=[item.id for item in graph.items if isinstance(item, g.Node) and item.kind == g.OUTCOME and not item.copy],
        edges=[_edge_line(e) for e in graph.edges],
    )


def _items(items, lines, pad, rankdir, copies) -> None:
    """One statement per node, one subgraph per cluster; stable ids are id-safe, so they need no escaping.

    The copies of an outcome (big layouts) share their attributes, computed once.
    """
    for item in items:
        if isinstance(item, c.Cluster):
            lines.append(f"{pad}subgraph {dot_id(item.name)} {{")
            lines.append(f"{pad}{INDENT}graph [{_cluster_attrs(item)}];")
            _items(item.items, lines, pad + INDENT, rankdir, copies)
            lines.append(f"{pad}}}")
        elif not item.copy:
            stable = item.stable_id if item.kind != c.COLLAPSED else g.stable_id(g.STATE, (*item.path, item.name))
            lines.append(f'{pad}{item.id} [{_node_attrs(item, rankdir)}, id="{stable}"];')
        else:
            key = (item.kind, item.name, item.path, item.marks)
            shared = copies.get(key)
            if shared is None:
                shared = copies[key] = (_node_attrs(item, rankdir), item.css_class)
            attrs, base = shared
            lines.append(f'{pad}{item.id} [{attrs}, id="{base}-copy{item.copy}", class="{base}"];')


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
    elif marks & g.GREYED or g.UNTAKEN in marks:
        pairs.update(color=_q(k["grey"]), fontcolor=_q(k["grey"]), fillcolor=_q(k["grey_fill"]), style=_q("dashed,rounded,filled"))
    return _attrs(pairs.items())


def _node_attrs(node, rankdir) -> str:
    k = COLORS
    kind = node.kind
    if kind == g.STATE or kind == g.START or kind == g.MISSING or (kind == g.OUTCOME and not node.path):
        return _attrs(_node_pairs(node))  # states, undefined targets, the start and the outcomes of the root
    if node.kind == c.FORK:
        size = (("width", "0.09"), ("height", "0.6")) if rankdir == "LR" else (("width", "0.6"), ("height", "0.09"))
        return _attrs([("shape", "box"), ("style", "filled"), ("fillcolor", _q(k["text"])), ("color", _q(k["text"])), ("label", '""'), *size, ("fixedsize", "true")])
    if node.kind == c.OUTCOME_MAP:
        return _attrs([("shape", "plaintext"), ("style", '""'), ("margin", "0"), ("label", f"<{_map_table(node)}>")])
    if node.kind == c.EMPTY:
        return _attrs([("shape", "plaintext"), ("style", '""'), ("label", dot_string(node.name)), ("fontcolor", _q(k["grey"]))])
    pairs = _node_pairs(node)
    if node.kind == g.OUTCOME and node.path:  # an exit node of a nested machine: small, single border
        pairs = _last_wins([*pairs, ("peripheries", "1"), ("fontsize", "9"), ("height", "0.3"), ("margin", _q("0.05,0.02"))])
    elif node.kind == c.COLLAPSED:
        pairs = _last_wins([*pairs, ("peripheries", "2")])
    return _attrs(pairs)


def _map_table(node) -> str:
    k = COLORS
    rows = "".join(f'<TR><TD PORT="{port}" ALIGN="LEFT">{dot_html(text)}</TD></TR>' for port, text in node.rows)
    return f'<TABLE BORDER="1" CELLBORDER="0" CELLSPACING="0" CELLPADDING="3" BGCOLOR="{k["outcome_fill"]}" COLOR="{k["outcome_line"]}">{rows}</TABLE>'


def _attrs(pairs) -> str:
    return ", ".join(f"{key}={value}" for key, value in pairs)


def _q(text: str) -> str:
    return f'"{text}"'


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
    elif marks & g.GREYED or g.UNTAKEN in marks:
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
    if edge.lhead:
        attrs = f"{attrs}, lhead={dot_id(edge.lhead)}" if attrs else f"lhead={dot_id(edge.lhead)}"
    tail = f"{edge.source}:{edge.port}" if edge.port else edge.source
    return f"{tail} -> {edge.target} [{attrs}];" if attrs else f"{tail} -> {edge.target};"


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
    elif marks & g.GREYED or g.UNTAKEN in marks:
        pairs += [("color", _q(c["grey"])), ("fontcolor", _q(c["grey"])), ("style", "dashed")]
    return _attrs(_last_wins(pairs))


def _label(graph) -> str:
    """The graph's HTML-like label: the machine's name, then the legend of lint marks."""
    rows = [f'<TR><TD ALIGN="LEFT"><B>{dot_html(graph.sm_id or "machine")}</B></TD></TR>']
    for mark, text in graph.legend:
        color, how = _LEGEND_STYLE[mark]
        rows.append(
            f'<TR><TD ALIGN="LEFT"><FONT POINT-SIZE="11"><FONT COLOR="{COLORS[color]}">{dot_html(how)}</FONT>'
            f'<FONT COLOR="{COLORS["text"]}">: {dot_html(text)}</FONT></FONT></TD></TR>'
        )
    return '<TABLE BORDER="0" CELLBORDER="0" CELLSPACING="1" CELLPADDING="1">' + "".join(rows) + "</TABLE>"
