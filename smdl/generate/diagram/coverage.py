"""Field coverage on a diagram (``smdl runs coverage SPEC --diagram OUT.svg``).

The picture of :mod:`smdl.generate.diagram.compose` with each transition labelled by how often
stored runs took it, and the transitions no run took drawn dashed and grey. Drawing merges the
outcomes of a state that lead to the same place into one edge; here such an edge is split in
two when only some of its outcomes were taken, so a dashed line always means "never taken".
"""

from __future__ import annotations

from collections.abc import Mapping

from smdl.generate.diagram import graph as g

Key = tuple[tuple[str, ...], str]  # (the path of the state a transition leaves, its outcome)


def _sources(graph) -> dict[str, tuple[str, ...]]:
    """Node id -> the path of the state whose transitions leave it: a state's (or a collapsed
    composite's) own path; an outcome node of a nested machine stands for its machine state."""
    found: dict[str, tuple[str, ...]] = {}
    for node in graph.nodes:
        if node.kind == g.OUTCOME and node.path:
            found[node.id] = tuple(node.path)
        elif node.kind not in (g.START, g.OUTCOME, g.MISSING):
            found[node.id] = (*node.path, node.name)
    return found


def _label(outcome: str, times: int) -> str:
    return f"{outcome} ({times}x)" if times else outcome


def with_coverage(graph, counts: Mapping[Key, int], runs: int):
    """``graph`` with its transitions' counts in ``counts`` drawn: labels ``outcome (Nx)``, the
    untaken ones dashed, and a legend line saying so."""
    sources = _sources(graph)
    edges = []
    for edge in graph.edges:
        path = sources.get(edge.source)
        if path is None or not edge.labels or edge.note:
            edges.append(edge)
            continue
        # an outcome node's edge carries its machine's outcome as its one label: that is the outcome taken
        taken = [(label, counts.get((path, label), 0)) for label in edge.labels]
        hit = tuple(_label(label, times) for label, times in taken if times)
        missed = tuple(label for label, times in taken if not times)
        if hit:
            edges.append(edge._replace(labels=hit))
        if missed:
            edges.append(edge._replace(labels=missed, marks=edge.marks | {g.UNTAKEN}))
    legend = (*graph.legend, (g.UNTAKEN, f"never taken in {runs} stored run(s)"))
    return graph._replace(edges=tuple(edges), legend=legend)
