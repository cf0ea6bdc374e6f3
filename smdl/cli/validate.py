"""``smdl validate``: option parsing only; the work is :func:`smdl.lint.execute`."""

from __future__ import annotations

import sys

import click

from smdl.report import FORMATTERS


def _codes(values):
    return [code for value in values for code in value.split(",")]


@click.command()
@click.argument("paths", nargs=-1, type=click.Path(allow_dash=True))
@click.option("--format", "-f", "format_", type=click.Choice(sorted(FORMATTERS)), default="text", show_default=True, help="Report format.")
@click.option("--select", multiple=True, metavar="CODES", help="Only these codes or prefixes (SM1, SM106); repeatable or comma-separated.")
@click.option("--ignore", multiple=True, metavar="CODES", help="Leave out these codes or prefixes; repeatable or comma-separated.")
@click.option("--strict", is_flag=True, help="Warnings fail the run too (exit 1).")
@click.option("--exit-zero", is_flag=True, help="Exit 0 even when there are findings.")
@click.option("--color", type=click.Choice(["auto", "always", "never"]), default="auto", show_default=True, help="Colour the text report (auto: on a terminal, unless NO_COLOR is set).")
@click.option("--stdin-filename", metavar="NAME", help="Name to report a spec read from - (stdin) under.")
@click.option("--parent", metavar="FILE", help="Check each spec merged over this parent spec (legacy YAML children).")
def validate(paths, format_, select, ignore, strict, exit_zero, color, stdin_filename, parent):
    """Check state machine specs: schema, names and graph.

    PATHS are spec files, directories (searched recursively for TOML files with
    `state_descriptions`) or - for standard input.

    Exit codes: 0 no errors, 1 errors (or warnings with --strict), 2 usage, IO or internal error.
    """
    from smdl.lint import Options, execute

    options = Options(
        paths=paths,
        format=format_,
        select=_codes(select),
        ignore=_codes(ignore),
        strict=strict,
        exit_zero=exit_zero,
        color=color,
        stdin_filename=stdin_filename,
        parent=parent,
    )
    sys.exit(execute(options))
