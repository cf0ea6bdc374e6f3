"""Mermaid ``stateDiagram-v2`` text from the intermediate graph (for Markdown on GitHub/GitLab)."""

from __future__ import annotations

import functools

from smdl.generate.diagram import graph as g
from smdl.generate.diagram.text import mermaid_text

# Class name -> style; the same colours as the DOT renderer.
_CLASSES = (
    ("success", "fill:#e2f3df,stroke:#2e7d32,stroke-width:2px"),
    ("outcome", "fill:#fbeedd,stroke:#b26a00,stroke-width:2px"),
    ("unreachable", "fill:#f3f3f3,stroke:#9a9a9a,color:#9a9a9a,stroke-dasharray:4 3"),
    ("trap", "fill:#fde4e2,stroke:#c62828,color:#8e1b1b,stroke-width:2px"),
    ("undefined", "fill:#ffffff,stroke:#c62828,color:#c62828,stroke-dasharray:4 3"),
)


def _class_of(node):
    marks = node.marks
    if node.kind == g.MISSING or g.UNDESCRIBED in marks:
        return "undefined" if marks & {g.UNDEFINED, g.UNDESCRIBED} else None
    if g.TRAP in marks:
        return "trap"
    if g.UNREACHABLE in marks:
        return "unreachable"
    if node.kind == g.OUTCOME:
        return "success" if g.SUCCESS in marks else "outcome"
    return None


def _label(node) -> str:
    if g.UNDEFINED in node.marks:
        return node.name + " (undefined)"
    if g.UNDESCRIBED in node.marks:
        return node.name + " (not described)"
    return node.name


@functools.lru_cache(maxsize=4096)
def _edge_label(labels: tuple) -> str:
    return f" : {mermaid_text(', '.join(labels))}" if labels else ""


def _edge_line(edge) -> str:
    source = "[*]" if edge.source == "start" else edge.source
    return f"{source} --> {edge.target}{_edge_label((edge.note,) if edge.note else edge.labels)}"


def _legend(graph) -> dict | None:
    """The legend as a note beside the first node (Mermaid has no graph label), or None.

    A machine with no node at all gets a lone ``legend`` state to carry it. The lines
    are smdl's own fixed texts (:data:`smdl.generate.diagram.graph.LEGEND`), written as they are:
    a note's body is plain text up to ``end note``.
    """
    if not graph.legend:
        return None
    anchor = next((n.id for n in graph.nodes if n.kind != g.START), None)
    return {"anchor": anchor, "lines": [text for _, text in graph.legend]}


def render_mermaid(graph) -> str:
    """The Mermaid text of ``graph``."""
    from smdl.generate.templating import render

    nodes = [f'state "{mermaid_text(_label(n))}" as {n.id}' for n in graph.nodes if n.kind != g.START]
    edges = [_edge_line(e) for e in graph.edges]
    members: dict = {}
    for node in graph.nodes:
        name = _class_of(node)
        if name:
            members.setdefault(name, []).append(node.id)
    classes = [{"name": name, "style": style, "ids": ",".join(members[name])} for name, style in _CLASSES if name in members]
    return render(
        "diagram.mermaid.j2",
        direction=graph.rankdir,
        title=mermaid_text(graph.sm_id or "machine"),
        nodes=nodes,
        edges=edges,
        classes=classes,
        legend=_legend(graph),
    )


def render_markdown(graph) -> str:
    """Mermaid text in a fenced block, ready to paste into a README."""
    return "```mermaid\n" + render_mermaid(graph) + "```\n"
