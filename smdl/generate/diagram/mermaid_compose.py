"""Mermaid ``stateDiagram-v2`` of a composed machine (:mod:`smdl.generate.diagram.compose`).

Mermaid cannot draw an edge between inner states of different composites, so a
composite is ``state c0 { [*] --> ... }`` holding its states and its exits (inner states
with the outcome classes), the parent's edges leave the composite itself, and edges
into it end at the composite. A concurrence is a composite with one ``--`` region per
branch; its outcome map is a note. Every edge is written in the innermost block that
holds both its ends.
"""

from __future__ import annotations

from smdl.generate.diagram import compose as c
from smdl.generate.diagram import graph as g
from smdl.generate.diagram.mermaid import _CLASSES, _class_of, _edge_label, _label, _legend
from smdl.generate.diagram.text import mermaid_text

INDENT = "    "
_COMPOSITE = (("composite", "stroke-width:3px"),)  # a composite drawn as one box (--depth)


class _Ids:
    """Mermaid ids: nodes keep theirs, clusters get ``c0``, ``c1``...; where each lives."""

    def __init__(self, graph):
        self.of_cluster: dict = {}
        self.container: dict = {}  # mermaid id -> tuple of enclosing cluster ids
        self.owner: dict = {}  # exit / outcome map node id -> its composite's id
        self.kinds: dict = {}  # node id -> kind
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
                self.kinds[item.id] = item.kind


def render_mermaid(graph) -> str:
    """The Mermaid text of the composed ``graph``."""
    from smdl.generate.templating import render

    ids = _Ids(graph)
    blocks: dict = {(): []}
    members: dict = {}
    lines = _items(graph.items, ids, blocks, (), members)
    for edge in graph.edges:
        line, where = _edge(edge, ids)
        if line is not None:
            blocks.setdefault(where, []).append(line)
    body = _assemble(lines, blocks, ())
    classes = [{"name": name, "style": style, "ids": ",".join(members[name])} for name, style in _CLASSES + _COMPOSITE if name in members]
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


def _edge(edge, ids):
    """``(line, block)`` of an edge, or ``(None, None)`` for the fork and outcome map wiring."""
    if ids.kinds.get(edge.source) == c.FORK or ids.kinds.get(edge.target) == c.OUTCOME_MAP:
        return None, None
    source = "[*]" if edge.source == "start" else ids.owner.get(edge.source, edge.source)
    target = ids.of_cluster[edge.lhead] if edge.lhead else edge.target
    where = _common(ids.container.get(source, ()), ids.container.get(target, ()))
    return f"{source} --> {target}{_edge_label((edge.note,) if edge.note else edge.labels)}", where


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
