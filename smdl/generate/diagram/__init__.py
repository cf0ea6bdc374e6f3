"""State diagrams: model -> intermediate graph -> one small renderer per format.

:mod:`smdl.generate.diagram.compose` extracts the picture once, for flat and composed machines
alike (states, clusters, outcomes, merged edges, lint marks, with the node kinds of
:mod:`smdl.generate.diagram.graph`); :mod:`smdl.generate.diagram.dot` and :mod:`smdl.generate.diagram.mermaid` only draw it, and
:mod:`smdl.generate.diagram.graphviz` turns DOT into SVG, PNG or PDF with the `dot` program.
"""

from __future__ import annotations

TEXT_FORMATS = ("dot", "mermaid", "markdown")
GRAPHVIZ_FORMATS = ("svg", "png", "pdf")
FORMATS = TEXT_FORMATS + GRAPHVIZ_FORMATS

# File extension -> format, for `-o FILE` without `--format`.
EXTENSIONS = {
    ".dot": "dot",
    ".gv": "dot",
    ".svg": "svg",
    ".png": "png",
    ".pdf": "pdf",
    ".mmd": "mermaid",
    ".mermaid": "mermaid",
    ".md": "markdown",
}


def render_text(graph, fmt: str, engine: str = "auto") -> str:
    """The diagram of ``graph`` as DOT, Mermaid or Markdown text (``engine``: the DOT layout)."""
    if fmt == "dot":
        from smdl.generate.diagram.dot import render_dot

        return render_dot(graph, engine)
    from smdl.generate.diagram.mermaid import render_markdown, render_mermaid

    return render_mermaid(graph) if fmt == "mermaid" else render_markdown(graph)


def render(graph, fmt: str, engine: str = "auto") -> bytes:
    """The diagram of ``graph`` in ``fmt``, as the bytes of the file to write."""
    if fmt in GRAPHVIZ_FORMATS:
        from smdl.generate.diagram.graphviz import run_dot

        return run_dot(render_text(graph, "dot", engine), fmt)
    return render_text(graph, fmt, engine).encode("utf-8")
