"""``smdl generate``: code generated from a spec."""

from __future__ import annotations

import click

from smdl.cli import CONTEXT, LazyGroup


@click.group(
    cls=LazyGroup,
    context_settings=CONTEXT,
    lazy_commands={
        "executor": "smdl.cli.generate_executor:executor",
        "tests": "smdl.cli.generate_tests:tests",
    },
)
def generate():
    """Generate Python code from a spec: a standalone executor, or a pytest suite."""
