"""Helpers shared by the commands that need a valid spec (run, render, generate)."""

from __future__ import annotations

import sys

import click

from smdl import exit_codes


def check(path: str, parent: str | None = None):
    """Validate ``path`` (over ``parent``) with the service: a :class:`smdl.validate.Checked`."""
    from smdl.validate import Session, Source

    return Session().validate(Source(path), parent)


def print_diagnostics(result, stream=None) -> None:
    """Print a result's diagnostics in the text format (coloured on a terminal), those of
    the files its composed spec references too: each is reported at its own file's line."""
    from smdl.lint import use_color
    from smdl.report import Summary, formatter

    stream = stream or sys.stderr
    color = use_color("auto", stream)
    results = [result, *result.others]
    stream.write(formatter("text")(results, Summary(results, []), color))


def load_valid(path: str, parent: str | None = None):
    """The :class:`smdl.validate.Checked` of ``path`` when it is usable, or print its errors and exit 2.

    Warnings are printed but do not stop the command. The answer's ``spec`` is the bound
    tree (flat or composed) and its ``inputs`` every file it was read from: an output option
    must never write over any of them.
    """
    return usable(check(path, parent), path)


def usable(checked, path: str):
    """``checked`` when its machine may be used, as :func:`load_valid` says; else exit 2."""
    result = checked.result
    parent = checked.parent
    if result.spec is None and not result.errors:
        click.echo(f"smdl: {path} is a library of machines (only `[machines]`): it has no root machine to use", err=True)
        sys.exit(exit_codes.USAGE)
    if not checked.usable:
        print_diagnostics(result)
        if parent and result.others and any(other.path == parent for other in result.others):
            click.echo(f"smdl: the parent spec {parent} has errors; fix them first (`smdl validate {parent}`)", err=True)
        else:
            over = f" --parent {parent}" if parent else ""
            click.echo(f"smdl: {path} has errors; fix them first (`smdl validate {path}{over}`)", err=True)
        sys.exit(exit_codes.USAGE)
    if result.diagnostics or any(other.diagnostics for other in result.others):
        print_diagnostics(result)
    return checked
