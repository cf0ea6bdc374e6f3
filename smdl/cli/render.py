"""``smdl render``: pictures of a machine."""

from __future__ import annotations

import click

from smdl.cli import CONTEXT, LazyGroup


@click.group(cls=LazyGroup, context_settings=CONTEXT, lazy_commands={"diagram": "smdl.cli.render_diagram:diagram"})
def render():
    """Render a spec: state diagrams in Graphviz (DOT, SVG, PNG, PDF) or Mermaid."""
