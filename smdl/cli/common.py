"""Helpers shared by the commands that need a valid spec (run, render, generate)."""

from __future__ import annotations

import sys

import click

from smdl import exit_codes


def validate_spec(path: str, parent: str | None = None):
    """Validate ``path`` (over ``parent``, see :mod:`smdl.resolve`); the :class:`smdl.pipeline.FileResult`."""
    if parent is not None:
        from smdl.resolve import validate_file

        return validate_file(path, parent)
    from smdl.pipeline import validate_path

    return validate_path(path)


def print_diagnostics(result, stream=None) -> None:
    """Print a result's diagnostics in the text format (coloured on a terminal), those of
    the files its composed spec references too: each is reported at its own file's line."""
    from smdl.lint import use_color
    from smdl.report import Summary, formatter

    stream = stream or sys.stderr
    color = use_color("auto", stream)
    results = [result, *result.others]
    stream.write(formatter("text")(results, Summary(results, []), color))


def tree_errors(result) -> int:
    """Errors in the spec and in every file it references: `validate` fails on any of them."""
    return result.errors + sum(other.errors for other in result.others)


def load_valid_spec(path: str, parent: str | None = None):
    """The :class:`smdl.model.MachineSpec` of ``path`` (flat or composed), or print its errors and exit 2.

    Warnings are printed but do not stop the command.
    """
    return valid_spec(validate_spec(path, parent), path, parent)


def load_valid_tree(path: str, parent: str | None = None):
    """The bound tree of ``path`` (as :func:`load_valid_spec`) and every file it was read from.

    The files are the spec, its ``--parent`` and each file its machines reference or extend:
    an output option must never write over any of them.
    """
    result = validate_spec(path, parent)
    return valid_spec(result, path, parent), input_files(result, path, parent)


def input_files(result, path: str, parent: str | None = None) -> list[str]:
    """``path``, then ``parent``, then the files ``result``'s composed spec references."""
    return [path, *([parent] if parent else []), *(other.path for other in result.others)]


def valid_spec(result, path: str, parent: str | None = None):
    """The spec of a validation ``result`` of ``path`` (over ``parent``), as :func:`load_valid_spec` says."""
    if result.spec is None and not result.errors:
        click.echo(f"smdl: {path} is a library of machines (only `[machines]`): it has no root machine to use", err=True)
        sys.exit(exit_codes.USAGE)
    if tree_errors(result) or result.spec is None:
        print_diagnostics(result)
        if parent and result.others and any(other.path == parent for other in result.others):
            click.echo(f"smdl: the parent spec {parent} has errors; fix them first (`smdl validate {parent}`)", err=True)
        else:
            over = f" --parent {parent}" if parent else ""
            click.echo(f"smdl: {path} has errors; fix them first (`smdl validate {path}{over}`)", err=True)
        sys.exit(exit_codes.USAGE)
    if result.diagnostics or any(other.diagnostics for other in result.others):
        print_diagnostics(result)
    return result.spec
