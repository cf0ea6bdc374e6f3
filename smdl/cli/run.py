"""``smdl run SPEC``: run a machine with its real state classes."""

from __future__ import annotations

import os
import sys

import click

from smdl.cli import CONTEXT


@click.command(context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("--path", "paths", multiple=True, metavar="DIR",
              help="Add DIR to the Python path to find state modules (repeatable). "
                   "The spec's own folder is always added.")
@click.option("--userdata", metavar="JSON", help="Initial userdata, a JSON object.")
@click.option("--set", "assignments", multiple=True, metavar="STATE.ARGUMENT=VALUE",
              help="Override a state's constructor argument; VALUE is JSON, else a string (repeatable).")
@click.option("--events", metavar="FILE",
              help="Write monitoring events as JSON lines to FILE (`-` for stdout); never the spec itself.")
@click.option("--success", multiple=True, metavar="OUTCOME",
              help="An outcome that counts as success (repeatable; default: the spec's `success_outcomes`, "
                   "else DONE when declared, else every outcome).")
@click.option("-q", "--quiet", is_flag=True, help="No live progress and no summary line.")
def run(spec, paths, userdata, assignments, events, success, quiet):
    """Run the machine in SPEC.

    A spec with errors is not run: its diagnostics are printed (exit 2). On a terminal
    the current state, the time in it and the transitions so far are shown live. The
    first Ctrl-C asks the running state to stop (the run ends as PREEMPTED), a second
    one stops at once.

    Exit codes: 0 a success outcome, 1 another outcome, 2 invalid spec or usage,
    3 an error during the run, 130 preempted by Ctrl-C.
    """
    from smdl.cli.common import load_valid_spec
    from smdl.runtime.driver import RunOptions, drive
    from smdl.runtime.loop import run_machine
    from smdl.runtime.machine import Machine

    machine = Machine(load_valid_spec(spec))
    folder = os.path.dirname(os.path.abspath(spec))
    options = RunOptions(
        userdata=userdata, assignments=assignments, events=events, success=success, quiet=quiet,
        paths=[*paths, folder], protect=[spec],
    )
    code = drive(
        machine.table,
        lambda table, board, on_event, chosen: run_machine(
            table, board, on_event, chosen, machine.states, machine.preemption
        ),
        machine.preemption,
        options,
        stdout=sys.stdout,
        stderr=sys.stderr,
    )
    sys.exit(code)
