"""Mermaid ``stateDiagram-v2`` text from the intermediate graph (for Markdown on GitHub/GitLab).

Mermaid cannot draw an edge between inner states of different composites, so a
composite is ``state c0 { [*] --> ... }`` holding its states and its exits (inner states
with the outcome classes), the parent's edges leave the composite itself, and edges
into it end at the composite. A concurrence is a composite with one ``--`` region per
branch; its outcome map is a note. Every edge is written in the innermost block that
holds both its ends.
"""

from __future__ import annotations

import functools

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram.text import mermaid_text

INDENT = "    "

# Class name -> style; the same colours as the DOT renderer.
_CLASSES = (
    ("success", "fill:#e2f3df,stroke:#2e7d32,stroke-width:2px"),
    ("outcome", "fill:#fbeedd,stroke:#b26a00,stroke-width:2px"),
    ("unreachable", "fill:#f3f3f3,stroke:#9a9a9a,color:#9a9a9a,stroke-dasharray:4 3"),
    ("trap", "fill:#fde4e2,stroke:#c62828,color:#8e1b1b,stroke-width:2px"),
    ("undefined", "fill:#ffffff,stroke:#c62828,color:#c62828,stroke-dasharray:4 3"),
    ("composite", "stroke-width:3px"),  # a composite drawn as one box (--depth)
)


def _class_of(node):
    marks = node.marks
    if node.kind == g.MISSING or g.UNDESCRIBED in marks:
        return "undefined" if marks & {g.UNDEFINED, g.UNDESCRIBED} else None
    if g.TRAP in marks:
        return "trap"
    if marks & g.GREYED:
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


class _Ids:
    """Mermaid ids: nodes keep theirs, clusters get ``c0``, ``c1``...; where each lives."""

    def __init__(self, graph):
        self.of_cluster: dict = {}
        self.container: dict = {}  # mermaid id -> tuple of enclosing cluster ids
        self.owner: dict = {}  # exit / outcome map node id -> its composite's id
        self.forks: set = set()  # fork bar ids: the edges from them are not drawn
        self.maps: set = set()  # outcome map ids: the edges into them are not drawn
        self._walk(graph.items, ())

    def _walk(self, items, where):
        for item in items:
            if isinstance(item, c.Cluster):
                cid = self.of_cluster[item.name] = f"c{len(self.of_cluster)}"
                self.container[cid] = where
                self._walk(item.items, where + (cid,))
                for node in item.items:
                    if isinstance(node, g.Node) and (node.kind == g.OUTCOME or node.kind == c.OUTCOME_MAP):
                        self.owner[node.id] = cid
            else:
                self.container[item.id] = where
                if item.kind == c.FORK:
                    self.forks.add(item.id)
                elif item.kind == c.OUTCOME_MAP:
                    self.maps.add(item.id)


def render_mermaid(graph) -> str:
    """The Mermaid text of ``graph``."""
    from smdl.generate.templating import render

    ids = _Ids(graph)
    blocks: dict = {(): []}
    members: dict = {}
    lines = _items(graph.items, ids, blocks, (), members)
    _edges(graph.edges, ids, blocks)
    body = _assemble(lines, blocks, ())
    classes = [{"name": name, "style": style, "ids": ",".join(members[name])} for name, style in _CLASSES if name in members]
    return render(
        "diagram.mermaid.j2",
        direction=graph.rankdir,
        title=mermaid_text(graph.sm_id or "machine"),
        nodes=body,
        edges=[],
        classes=classes,
        legend=_legend(graph),
    )


def _items(items, ids, blocks, where, members) -> list:
    """Lines declaring ``items``: ("line", text) or ("block", cluster id, header, regions)."""
    out: list = []
    for item in items:
        if isinstance(item, c.Cluster):
            cid = ids.of_cluster[item.name]
            inner = where + (cid,)
            blocks.setdefault(inner, [])
            label = mermaid_text(item.label.replace("\n", ", "))
            if item.kind == c.CONCURRENCE_CLUSTER:
                regions = []
                for branch in item.items:
                    if isinstance(branch, g.Node) and branch.kind in (c.FORK, c.OUTCOME_MAP):
                        continue
                    region = _items([branch], ids, blocks, inner, members)
                    entry = ids.of_cluster[branch.name] if isinstance(branch, c.Cluster) else branch.id
                    regions.append([*region, ("line", f"[*] --> {entry}")])
                record = next(n for n in item.items if isinstance(n, g.Node) and n.kind == c.OUTCOME_MAP)
                note = [f"note right of {cid}", *(f"{INDENT}{_note_line(text)}" for _, text in record.rows), "end note"]
            else:
                start = [("line", f"[*] --> {ids.of_cluster.get(s, s)}") for s in item.start]
                regions = [[*_items(item.items, ids, blocks, inner, members), *start]]
                note = []
            out.append(("line", f'state "{label}" as {cid}'))
            out.append(("block", cid, regions))
            out.extend(("line", line) for line in note)
        elif item.kind != g.START:
            text = item.label.replace("\n", " — ") if item.kind == c.COLLAPSED else _label(item)
            out.append(("line", f'state "{mermaid_text(text)}" as {item.id}'))
            name = _class_of(item) or ("composite" if item.kind == c.COLLAPSED else None)
            if name:
                members.setdefault(name, []).append(item.id)
    return out


def _edges(edges, ids, blocks) -> None:
    """Each edge's line, in the innermost block that holds both its ends (none for the fork and map wiring)."""
    forks, maps, owner, container, of_cluster = ids.forks, ids.maps, ids.owner, ids.container, ids.of_cluster
    top = blocks[()]
    if not of_cluster:  # no composite drawn open: no wiring, and every edge is at the top
        top.extend(f"{'[*]' if edge.source == 'start' else edge.source} --> {edge.target}"
                   f"{_edge_label((edge.note,) if edge.note else edge.labels)}" for edge in edges)
        return
    for edge in edges:
        tail, head = edge.source, edge.target
        if tail in forks or head in maps:
            continue
        source = "[*]" if tail == "start" else owner.get(tail, tail)
        target = of_cluster[edge.lhead] if edge.lhead else head
        line = f"{source} --> {target}{_edge_label((edge.note,) if edge.note else edge.labels)}"
        a, b = container.get(source), container.get(target)
        (blocks.setdefault(_common(a, b), []) if a and b else top).append(line)


def _note_line(text: str) -> str:
    """A line of a note: names escaped, and never read as the note's ``end note``."""
    line = mermaid_text(text)
    return "#101;" + line[1:] if line[:3].lower() == "end" else line


def _common(a, b) -> tuple:
    n = 0
    while n < min(len(a), len(b)) and a[n] == b[n]:
        n += 1
    return a[:n]


def _assemble(lines, blocks, where, level=0) -> list:
    pad = INDENT * level
    out = []
    for entry in lines:
        if entry[0] == "line":
            out.append(pad + entry[1])
            continue
        _, cid, regions = entry
        out.append(f"{pad}state {cid} {{")
        inner = where + (cid,)
        for number, region in enumerate(regions):
            if number:
                out.append(f"{pad}{INDENT}--")
            out.extend(_assemble(region, blocks, inner, level + 1))
        out.extend(f"{pad}{INDENT}{line}" for line in blocks.get(inner, ()))
        out.append(f"{pad}}}")
    if level == 0:
        out.extend(blocks.get((), ()))
    return out


def render_markdown(graph) -> str:
    """Mermaid text in a fenced block, ready to paste into a README."""
    return "```mermaid\n" + render_mermaid(graph) + "```\n"
