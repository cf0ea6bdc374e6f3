"""``smdl generate executor SPEC -o FILE.py``: a standalone Python executor of a spec."""

from __future__ import annotations

import sys

import click

from smdl import exit_codes
from smdl.cli import CONTEXT


@click.command(context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", default="-", show_default=True, metavar="FILE.py",
              help="Where to write the executor (`-` for stdout); an existing file is replaced atomically, "
                   "never the spec itself nor a state module it names.")
@click.option("--check", is_flag=True,
              help="Write nothing; exit 1 (and say how) when FILE.py is not what would be generated now.")
@click.option("--parent", metavar="FILE", help="Compile SPEC merged over this parent spec (legacy YAML children).")
def executor(spec, output, check, parent):
    """Compile SPEC into a standalone Python module that runs the machine.

    The module imports only the standard library and the state modules the spec
    names (no smdl needed where it runs); nested machines and concurrences (in threads) are
    resolved now and embedded as data. It exposes run(), execute(), request_preempt()
    and main(), and `python FILE.py` runs the machine with the options of `smdl run`
    (`--param NAME=VALUE` too, when the root machine declares `[parameters]`).
    A spec with errors is not compiled: its diagnostics are printed (exit 2).
    """
    from smdl.cli.common import load_valid
    from smdl.cli.output import deliver, refuse_input, refuse_state_module
    from smdl.generate.codegen.executor import generate_executor

    if not check:
        refuse_input("generate executor", output, [spec, parent], parent)
    checked = load_valid(spec, parent)
    if not check:
        refuse_input("generate executor", output, checked.inputs, parent)
        refuse_state_module("generate executor", output, checked.spec, spec)
    try:
        text = generate_executor(checked.spec, spec)
    except ValueError as exc:  # the embedded runtime or the parameter placeholders failed their checks
        click.echo(f"smdl generate executor: internal error: {exc}", err=True)
        sys.exit(exit_codes.USAGE)
    deliver("generate executor", text, output, check, "regenerate it")
