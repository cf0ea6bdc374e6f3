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


def load_valid(path: str, parent: str | None = None, composite: bool = False):
    """The :class:`smdl.validate.Checked` of ``path`` when it is usable, or print its errors and exit 2.

    Warnings are printed but do not stop the command. ``composite``: the command runs
    nested machines and concurrences (else they are refused with one line). The answer's
    ``spec`` is the bound tree and its ``inputs`` every file it was read from: an output
    option must never write over any of them.
    """
    return usable(check(path, parent), path, composite)


def usable(checked, path: str, composite: bool = False):
    """``checked`` when its machine may be used, as :func:`load_valid` says; else exit 2."""
    result = checked.result
    if result.spec is None and not result.errors:
        click.echo(f"smdl: {path} is a library of machines (only `[machines]`): it has no root machine to use", err=True)
        sys.exit(exit_codes.USAGE)
    if not checked.usable:
        print_diagnostics(result)
        click.echo(f"smdl: {path} has errors; fix them first (`smdl validate {path}`)", err=True)
        sys.exit(exit_codes.USAGE)
    if result.diagnostics or any(other.diagnostics for other in result.others):
        print_diagnostics(result)
    if not composite:
        refuse_composite(result.spec)
    return checked


def refuse_composite(spec) -> None:
    """Exit 2 with one line when ``spec`` nests machines: the command does not run them yet."""
    if spec is None or not spec.is_composite:
        return
    click.echo(f"smdl: nested machines and concurrent states are not supported by `{command_name()}` yet", err=True)
    sys.exit(exit_codes.USAGE)


def command_name() -> str:
    """The running command as a user types it: ``smdl generate executor``."""
    context = click.get_current_context(silent=True)
    names = []
    while context is not None:
        names.append(context.info_name or "")
        context = context.parent
    names.reverse()
    return " ".join(["smdl", *names[1:]]) if names else "smdl"
