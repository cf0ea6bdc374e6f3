"""``smdl convert SPEC.yaml [-o OUT.toml] [--parent P] [--check]``: legacy YAML to the TOML dialect."""

from __future__ import annotations

import click

from smdl import exit_codes
from smdl.cli import CONTEXT


@click.command(context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", default="-", show_default=True, metavar="OUT.toml",
              help="Where to write the TOML spec (`-` for stdout); an existing file is replaced atomically.")
@click.option("--parent", metavar="FILE", default=None,
              help="The parent spec the YAML file was loaded over (`~parent_sm_config_file`); writes the resolved machine.")
@click.option("--check", is_flag=True,
              help="Write nothing; exit 1 (and say how) when OUT.toml is not what would be written now.")
def convert(spec, output, parent, check):
    """Convert a legacy YAML spec (mas_execution_manager's form) to the TOML dialect.

    The first state described becomes `initial_state = true`, transition and argument
    lists become tables, header comments are kept and values are written exactly. A
    null value (TOML has none) or anything else TOML cannot say stops the conversion
    with its line (exit 2), and so does a YAML file that is not a spec. Findings about the
    machine itself are carried over as they are, and counted in a note on stderr.
    """
    from smdl.generate.convert import ConversionError, convert_file

    try:
        text, notes = convert_file(spec, parent)
    except ConversionError as exc:
        click.echo(f"smdl convert: error: {exc}", err=True)
        raise SystemExit(exit_codes.USAGE) from None
    for note in notes:
        click.echo(f"smdl convert: note: {note}", err=True)
    from smdl.cli.output import deliver, refuse_input

    if not check:
        refuse_input("convert", output, [spec, parent], parent)
    deliver("convert", text, output, check, "convert it again")
    if not check:
        from smdl.generate.convert import findings_note

        note = findings_note(text, output)
        if note is not None:
            click.echo(f"smdl convert: note: {note}", err=True)
