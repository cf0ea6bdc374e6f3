"""``smdl generate executor SPEC -o FILE.py``: a standalone Python executor of a spec."""

from __future__ import annotations

import click

from smdl.cli import CONTEXT
from smdl.exit_codes import USAGE


@click.command(context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", default="-", show_default=True, metavar="FILE.py",
              help="Where to write the executor (`-` for stdout); an existing file is replaced atomically, "
                   "never the spec itself.")
@click.option("--check", is_flag=True,
              help="Write nothing; exit 1 (and say how) when FILE.py is not what would be generated now.")
@click.option("--parent", metavar="FILE", help="Compile SPEC merged over this parent spec (legacy YAML children).")
def executor(spec, output, check, parent):
    """Compile SPEC into a standalone Python module that runs the machine.

    The module imports only the standard library and the state modules the spec
    names (no smdl needed where it runs); it exposes run(), execute(), request_preempt()
    and main(), and `python FILE.py` runs the machine with the options of `smdl run`.
    A spec with errors is not compiled: its diagnostics are printed (exit 2).
    """
    from smdl.cli.common import load_valid_spec
    from smdl.codegen.executor import generate_executor
    from smdl.fileio import same_file

    inputs = [spec] if parent is None else [spec, parent]
    if output != "-" and not check and same_file(output, inputs) is not None:
        click.echo(f"smdl: -o {output} is the spec itself: refusing to overwrite it", err=True)
        raise SystemExit(USAGE)
    text = generate_executor(load_valid_spec(spec, parent), spec)
    if check:
        if output == "-":
            raise click.UsageError("--check needs -o FILE.py: the file to compare with")
        from smdl.cli.drift import check_file

        raise SystemExit(check_file(output, text.encode("utf-8"), "regenerate it"))
    if output == "-":
        click.echo(text, nl=False)
        return
    from smdl.fileio import write_atomic

    try:
        write_atomic(output, text)
    except OSError as exc:
        click.echo(f"smdl: cannot write {output}: {exc.strerror or exc}", err=True)
        raise SystemExit(USAGE) from None
    click.echo(f"smdl: wrote {output}", err=True)
