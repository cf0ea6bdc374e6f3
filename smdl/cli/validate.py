"""``smdl validate``: option parsing only; the work is :func:`smdl.lint.execute`."""

from __future__ import annotations

import sys

import click

from smdl.cli import CONTEXT
from smdl.report import FORMATTERS


def _codes(values):
    return [code for value in values for code in value.split(",")]


@click.command(context_settings=CONTEXT)
@click.argument("paths", nargs=-1, type=click.Path(allow_dash=True))
@click.option("-f", "--format", "format_", type=click.Choice(sorted(FORMATTERS)), default="text", show_default=True,
              help="Report format.")
@click.option("--select", multiple=True, metavar="CODES",
              help="Only these codes or prefixes (SM1, SM106); repeatable or comma-separated. "
                   "SM001-SM099 (unreadable, not TOML, schema) are always reported.")
@click.option("--ignore", multiple=True, metavar="CODES",
              help="Leave out these codes or prefixes; repeatable or comma-separated. "
                   "SM001-SM099 are always reported.")
@click.option("--strict", is_flag=True, help="Warnings fail the run too (exit 1).")
@click.option("--exit-zero", is_flag=True, help="Exit 0 even when there are findings.")
@click.option("--specs-only", is_flag=True,
              help="Skip named files that are not specs (no top-level key of the language) instead of "
                   "failing on them; for pre-commit hooks that are handed every TOML file.")
@click.option("--color", type=click.Choice(["auto", "always", "never"]), default="auto", show_default=True,
              help="Colour the text report (auto: on a terminal, unless NO_COLOR is set).")
@click.option("--stdin-filename", metavar="NAME", help="Name to report a spec read from - (stdin) under.")
@click.option("--source", "sources", multiple=True, metavar="DIR",
              help="Check specs against the state classes under DIR (read, never imported); repeatable. "
                   "Default: `[tool.smdl] source` in pyproject.toml.")
@click.option("--parent", metavar="FILE", help="Check each spec merged over this parent spec (legacy YAML children).")
@click.option("--references-within", "within", metavar="DIR", type=click.Path(exists=True, file_okay=False),
              help="`machine` and `extends` references may only name files under DIR; one outside is SM113, never read. "
                   "Default: the repository root (the nearest folder upward with .git or pyproject.toml), else the spec's folder.")
@click.option("--fix", "fix", is_flag=True,
              help="Apply the safe fixes of the findings to the files (- prints the fixed text), then report what remains.")
@click.option("--diff", is_flag=True, help="Print the fixes as a unified diff instead of writing them; exit 1 if there are any.")
@click.option("--unsafe-fixes", is_flag=True, help="With --fix or --diff, also apply the fixes marked unsafe.")
def validate(paths, format_, select, ignore, strict, exit_zero, specs_only, color, stdin_filename, sources, parent, within,
             fix, diff, unsafe_fixes):
    """Check state machine specs: schema, names and graph.

    PATHS are spec files, directories (searched recursively for TOML and legacy YAML files
    with any of `sm_id`, `states`, `outcomes`, `state_descriptions`) or - for standard input. Each
    file is checked once, however often it is named.

    With --fix the findings that carry a safe fix are fixed in place first (the report then
    shows what remains); --diff shows those fixes instead (exit 1 when there are any).

    Exit codes: 0 no errors, 1 errors (or warnings with --strict), 2 usage, IO or
    internal error, 130 interrupted.
    """
    from smdl.lint import execute, options_for
    from smdl.validate.config import ConfigError

    try:
        options = options_for(
            paths,
            sources,
            format=format_,
            select=_codes(select),
            ignore=_codes(ignore),
            strict=strict,
            exit_zero=exit_zero,
            color=color,
            stdin_filename=stdin_filename,
            specs_only=specs_only,
            parent=parent,
            references_within=within,
        )
    except ConfigError as exc:
        raise click.UsageError(str(exc)) from None
    if unsafe_fixes and not (fix or diff):
        raise click.UsageError("--unsafe-fixes applies with --fix or --diff")
    if fix or diff:
        from smdl.cli.fixing import execute as fix_and_report

        sys.exit(fix_and_report(options, diff=diff, unsafe=unsafe_fixes))
    sys.exit(execute(options))
