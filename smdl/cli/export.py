"""``smdl export scxml SPEC [-o OUT.scxml]``: the machine as a W3C SCXML document."""

from __future__ import annotations

import click

from smdl import exit_codes
from smdl.cli import CONTEXT


@click.group(context_settings=CONTEXT)
def export():
    """Export a machine to another state machine format."""


@export.command(context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", default="-", show_default=True, metavar="OUT.scxml",
              help="Where to write the document (`-` for stdout); an existing file is replaced atomically.")
@click.option("--parent", metavar="FILE", default=None, help="Export SPEC merged over this parent spec (legacy YAML children).")
@click.option("--check", is_flag=True, help="Write nothing; exit 1 (and say how) when OUT.scxml is not what would be written now.")
def scxml(spec, output, parent, check):
    """Write SPEC as an SCXML document that any SCXML processor can load and run.

    Each state invokes its class (`<invoke type="smdl:python">` with one `<param>` per
    argument); a returned outcome is the event `outcome.NAME`; machine outcomes are
    `<final>` states; the event `smdl.preempt` ends the run in `smdl.PREEMPTED`.
    A spec with errors is not exported: its diagnostics are printed (exit 2).
    """
    import os

    from smdl.cli.common import load_valid_spec
    from smdl.export.scxml import to_scxml

    text = to_scxml(load_valid_spec(spec, parent), os.path.basename(spec))
    if check:
        if output == "-":
            raise click.UsageError("--check needs -o OUT.scxml: the file to compare with")
        from smdl.cli.drift import check_file

        raise SystemExit(check_file(output, text.encode("utf-8"), "export it again"))
    if output == "-":
        click.echo(text, nl=False)
        return
    from smdl.fileio import same_file, write_atomic

    clash = same_file(output, [spec] + ([parent] if parent else []))
    if clash:
        click.echo(f"smdl export: error: refusing to overwrite the input {clash}", err=True)
        raise SystemExit(exit_codes.USAGE)
    try:
        write_atomic(output, text)
    except OSError as exc:
        click.echo(f"smdl export: error: cannot write {output}: {exc.strerror or exc}", err=True)
        raise SystemExit(exit_codes.USAGE) from None
    click.echo(f"smdl: wrote {output}", err=True)
