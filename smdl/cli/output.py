"""Delivering a generated text: to stdout, to a file (atomically), or compared with it (--check).

Shared by the commands that turn one spec into one file (generate executor, convert,
export scxml), so they refuse the same things with the same words: a `-o` that is one
of their inputs, a `--check` without a file to compare with.
"""

from __future__ import annotations

import click

from smdl import exit_codes


def refuse_input(command: str, output: str, inputs, parent: str | None = None) -> None:
    """Exit 2 when ``output`` is one of ``inputs`` (the spec first, then its parent, then the
    files a composed spec references: :attr:`smdl.validate.Checked.inputs`): writing would
    destroy it. Before the spec is validated, ``inputs`` is the spec and its parent."""
    from smdl.validate import clash as input_clash

    inputs = [path for path in inputs if path]
    clash = input_clash(output, inputs)
    if clash is not None:
        if clash == inputs[0]:
            what = "the spec itself"
        elif parent is not None and clash == parent:
            what = f"the parent spec {clash}"
        else:
            what = f"{clash}, a file the spec references"
        click.echo(f"smdl {command}: error: -o {output} is {what}: refusing to overwrite it", err=True)
        raise SystemExit(exit_codes.USAGE)


def deliver(command: str, text: str, output: str, check: bool, again: str) -> None:
    """Write ``text`` to ``output`` (``-``: stdout), or with ``check`` exit by whether it is current.

    ``again`` is the advice printed when ``--check`` finds the file out of date
    ("regenerate it", "convert it again").
    """
    if check:
        if output == "-":
            raise click.UsageError("--check needs -o FILE: the file to compare with")
        from smdl.cli.drift import check_file

        raise SystemExit(check_file(output, text.encode("utf-8"), again))
    if output == "-":
        click.echo(text, nl=False)
        return
    from smdl.fileio import write_atomic

    try:
        write_atomic(output, text)
    except OSError as exc:
        click.echo(f"smdl {command}: error: cannot write {output}: {exc.strerror or exc}", err=True)
        raise SystemExit(exit_codes.USAGE) from None
    click.echo(f"smdl: wrote {output}", err=True)
