"""``smdl generate tests``: option parsing; the work is :func:`execute`."""

from __future__ import annotations

import os
import sys
from typing import NamedTuple

import click

from smdl.exit_codes import FINDINGS, OK, USAGE


class Options(NamedTuple):
    spec: str
    output: str
    target: str = "runtime"
    force: bool = False
    check: bool = False
    parent: str | None = None


@click.command()
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", required=True, metavar="DIR", help="Folder to write the test modules to (created when missing).")
@click.option("--target", type=click.Choice(["runtime", "executor"]), default="runtime", show_default=True, help="Run the machine tests against the smdl runtime or a generated executor.")
@click.option("--force", is_flag=True, help="Also overwrite existing state-test files (yours); says which were replaced.")
@click.option("--check", is_flag=True, help="Write nothing; exit 1 when the machine tests are out of date or a file is missing.")
@click.option("--parent", metavar="FILE", help="Generate tests of SPEC merged over this parent spec (legacy YAML children).")
def tests(spec, output, target, force, check, parent):
    """Generate a pytest suite for SPEC in DIR.

    The machine-test module (fully generated, rewritten every time) takes every
    transition with scripted fake states. One state-test module per state is created
    once, as a skeleton for you to finish, and never overwritten without --force.
    Only a spec without errors gets tests.

    Exit codes: 0 written (or up to date), 1 --check found a difference, 2 usage, IO or spec errors.
    """
    sys.exit(execute(Options(spec, output, target, force, check, parent)))


def execute(options: Options) -> int:
    from smdl.cli.common import load_valid
    from smdl.generate.testgen import composed, files

    checked = load_valid(options.spec, options.parent)
    spec = checked.spec
    if spec.initial_state is None:
        click.echo(f"smdl: {options.spec} has no initial state; nothing to test", err=True)
        return USAGE
    if os.path.exists(options.output) and not os.path.isdir(options.output):
        click.echo(f"smdl: {options.output} is a file, not a folder: -o names the folder to write the tests to", err=True)
        return USAGE
    planned = composed.plan(spec, options.spec, options.output, options.target)
    if options.check:
        return _check(files.check(planned, inputs=checked.inputs))
    try:
        actions = files.write(planned, force=options.force, inputs=checked.inputs)
    except OSError as error:
        click.echo(f"smdl: cannot write to {options.output}: {error.strerror or error}", err=True)
        return USAGE
    blocked = [action for action in actions if action.action == files.BLOCKED]
    for action in blocked:
        click.echo(f"smdl: {action.path}: {action.why}", err=True)
    if blocked:
        click.echo("smdl: nothing was written", err=True)
        return USAGE
    for action in actions:
        _report(action)
    return OK


_SAID = {
    "created": "created",
    "wrote": "rewrote",
    "unchanged": "unchanged",
    "kept": "kept (yours; --force overwrites it)",
    "replaced": "REPLACED (--force: your edits in it are gone)",
}


def _report(action) -> None:
    click.echo(f"smdl: {_SAID[action.action]}: {action.path}", err=True)


def _check(problems) -> int:
    for path, problem in problems:
        click.echo(f"smdl: {path}: {problem}; run the same command without --check", err=True)
    if problems:
        return FINDINGS
    click.echo("smdl: generated tests are up to date", err=True)
    return OK
