"""``smdl export scxml SPEC [-o OUT.scxml]``: the machine as a W3C SCXML document."""

from __future__ import annotations

import click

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
    A nested machine is a compound `<state>`, a concurrence a `<parallel>`.
    A spec with errors is not exported: its diagnostics are printed (exit 2).
    """
    import os
    import sys

    from smdl import exit_codes
    from smdl.cli.common import load_valid
    from smdl.cli.output import deliver, refuse_input
    from smdl.generate.export.scxml import to_scxml

    if not check:
        refuse_input("export", output, [spec, parent], parent)
    from smdl.generate.export.scxml_text import ExportError

    checked = load_valid(spec, parent)
    if not check:
        refuse_input("export", output, checked.inputs, parent)
    try:
        text = to_scxml(checked.spec, os.path.basename(spec))
    except ExportError as error:
        click.echo(f"smdl: {error}", err=True)
        sys.exit(exit_codes.USAGE)
    deliver("export", text, output, check, "export it again")
