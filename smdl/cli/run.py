"""``smdl run SPEC``: run a machine with its real state classes."""

from __future__ import annotations

import os
import sys

import click

from smdl import exit_codes
from smdl.cli import CONTEXT


@click.command(context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("--path", "paths", multiple=True, metavar="DIR",
              help="Add DIR to the Python path to find state modules (repeatable). "
                   "The spec's own folder is always added.")
@click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
              help="Bind a parameter of the root machine; VALUE is JSON, else a string (repeatable).")
@click.option("--userdata", metavar="JSON", help="Initial userdata, a JSON object.")
@click.option("--set", "assignments", multiple=True, metavar="STATE.ARGUMENT=VALUE",
              help="Override a state's constructor argument; VALUE is JSON, else a string (repeatable).")
@click.option("--events", metavar="FILE",
              help="Write monitoring events as JSON lines to FILE (`-` for stdout); never the spec itself.")
@click.option("--success", multiple=True, metavar="OUTCOME",
              help="An outcome that counts as success (repeatable; default: the spec's `success_outcomes`, "
                   "else DONE when declared, else every outcome).")
@click.option("--context", "context", multiple=True, metavar="NAME=VALUE",
              help="A run-context entry: constructor parameters named NAME get VALUE (JSON, else a string; "
                   "repeatable). The spec's arguments win over it.")
@click.option("--construct", type=click.Choice(["lazy", "eager"]), default="lazy", show_default=True,
              help="Build each state on its first entry, or every state before the first runs.")
@click.option("--preempt", type=click.Choice(["end", "follow"]), default="end", show_default=True,
              help="On preemption end the run as PREEMPTED, or follow the preempted state's outcome "
                   "through the transitions (as SMACH does).")
@click.option("--ignore-userdata-keys", is_flag=True,
              help="Give every state the whole userdata, even those that declare input and output keys.")
@click.option("--legacy", is_flag=True,
              help="Run a spec the original loaders accepted: no initial state, several initial states and "
                   "listed but undescribed states are forgiven, each with a warning.")
@click.option("-q", "--quiet", is_flag=True, help="No live progress and no summary line.")
@click.option("--parent", metavar="FILE", help="Run SPEC merged over this parent spec (legacy YAML children).")
@click.option("--store", metavar="URL",
              help="Also write the run into a run store, with a checkpoint per step: sqlite: (the default file "
                   "in the user's data folder), sqlite:///path/runs.db, a file name, or postgresql://user@host/db.")
@click.option("--robot", metavar="NAME", help="The robot the run is stored and monitored under (default: the host "
                                             "name).")
@click.option("--monitor", metavar="URL", envvar="SMDL_MONITOR",
              help="Also send the events to a `smdl monitor` at URL (http://HOST:8765), in the background: a monitor "
                   "that is down, slow or refuses the token never slows the run nor changes its exit code. Also read "
                   "from SMDL_MONITOR.")
@click.option("--token-file", metavar="FILE", envvar="SMDL_TOKEN_FILE",
              help="The file holding the monitor's token (sent as Authorization: Bearer). Also read from "
                   "SMDL_TOKEN_FILE.")
@click.option("--resume", metavar="RUN_ID|last",
              help="Start a new run where that stored run stopped: its state runs again with the userdata it was "
                   "entered with (needs --store; `last`: the newest unfinished or failed run of this machine).")
@click.option("--force", is_flag=True, help="With --resume: resume even though the spec changed or the checkpoint "
                                            "is partial (a warning says what).")
def run(spec, paths, params, userdata, assignments, events, success, context, construct, preempt, ignore_userdata_keys,
        legacy, quiet, parent, store=None, robot=None, resume=None, force=False, monitor=None, token_file=None):
    """Run the machine in SPEC.

    A spec with errors is not run: its diagnostics are printed (exit 2). On a terminal
    the current state, the time in it and the transitions so far are shown live. The
    first Ctrl-C asks the running state to stop (the run ends as PREEMPTED, or with
    --preempt follow goes where the state's outcome leads), a second one stops at once.

    Exit codes: 0 a success outcome, 1 another outcome, 2 invalid spec or usage,
    3 an error during the run, 130 preempted by Ctrl-C (SIGTERM 143, SIGHUP 129).
    """
    try:
        _run(spec, paths, params, userdata, assignments, events, success, context, construct, preempt,
             ignore_userdata_keys, legacy, quiet, parent, store, robot, resume, force, monitor, token_file)
    except KeyboardInterrupt:  # Ctrl-C before the run started (while loading the spec): not click's "Aborted!"
        click.echo("\nsmdl: interrupted before the run started", err=True)
        sys.exit(exit_codes.INTERRUPTED)


def _run(spec, paths, params, userdata, assignments, events, success, context, construct, preempt,
         ignore_userdata_keys, legacy, quiet, parent, store=None, robot=None, resume=None, force=False, monitor=None,
         token_file=None):
    from smdl.cli.common import load_valid
    from smdl.runtime.driver import RunOptions, drive, exit_process, running_threads
    from smdl.runtime.machine import Machine

    before = running_threads()

    if params and (legacy or parent is not None):
        click.echo("smdl: --param binds parameters of a spec's root machine; it cannot be combined with "
                   f"{'--legacy' if legacy else '--parent'}", err=True)
        sys.exit(exit_codes.USAGE)
    if resume is not None and store is None:
        click.echo("smdl: --resume needs --store URL: the store that holds the run to resume", err=True)
        sys.exit(exit_codes.USAGE)
    if force and resume is None:
        click.echo("smdl: --force only applies to --resume", err=True)
        sys.exit(exit_codes.USAGE)
    files = [spec]  # every input of the machine: --events must never overwrite any of them
    found: list = []  # the validation service's answer (its digest is the run store's spec_sha256)
    if legacy:
        tree = load_legacy_spec(spec, quiet, parent, files, found)
    elif params and parent is None:
        tree = load_with_parameters(spec, params, files, found)
    else:
        checked = load_valid(spec, parent)
        tree, files = checked.spec, checked.inputs
        found.append(checked)
    machine = Machine(tree)
    folder = os.path.dirname(os.path.abspath(spec))
    table, runner, recorders = machine.table, machine.runner(), []
    if store is not None:
        from smdl.cli import run_store

        robot = robot or run_store.default_robot()
        digest = found[0].digest if found else None
        opened = run_store.open_for_run(store, resume)
        if opened is not None and events:
            run_store.refuse_events_over(events, opened)
        resumed_from = None
        if resume is not None:
            old, where, stored = run_store.resume_point(opened, resume, table.sm_id, robot, digest, force, table)
            table, resumed_from = run_store.resumed_table(table, where), old.run_id
            userdata = run_store.merged_userdata(stored, userdata)
        if opened is not None:
            runner, recorders = run_store.recording(runner, opened, robot, table.outcomes, digest,
                                                    os.path.abspath(spec), resumed_from, run_store.places(table))
    options = RunOptions(
        userdata=userdata, assignments=assignments, events=events, success=success, quiet=quiet,
        paths=[*paths, folder], protect=files, context=context, construct=construct, preempt=preempt,
        check_keys=not ignore_userdata_keys, monitor=monitor, robot=robot, token_file=token_file,
    )
    code = drive(
        table,
        runner,
        machine.preemption,
        options,
        stdout=sys.stdout,
        stderr=sys.stderr,
    )
    for recorder in recorders:
        recorder.close()
    exit_process(code, before, sys.stderr)


def load_legacy_spec(path: str, quiet: bool, parent: str | None = None, files: list | None = None,
                     found: list | None = None):
    """The spec of ``path`` under the original loaders' rules (``--legacy``), or print why not and exit 2.

    ``files``, when given, becomes every input of the machine (the spec, its parent, ...).
    """
    from smdl import exit_codes
    from smdl.cli.common import check, print_diagnostics
    from smdl.validate.legacy import forgiven, legacy_spec

    checked = check(path, parent)
    if found is not None:
        found.append(checked)
    result = checked.result
    if files is not None:
        files[:] = checked.inputs
    spec, warnings, errors = legacy_spec(result)
    if spec is None:
        print_diagnostics(result)
        click.echo(f"smdl: {path} has errors that --legacy does not forgive; fix them first", err=True)
        sys.exit(exit_codes.USAGE)
    if not quiet:
        for warning in warnings:
            click.echo(f"smdl: warning: {warning}", err=True)
    result.diagnostics = [d for d in result.diagnostics if not forgiven(d)]
    if result.diagnostics and not quiet:
        print_diagnostics(result)
    return spec


def load_with_parameters(path: str, items, files: list | None = None, found: list | None = None):
    """The tree of ``path`` with the root's parameters bound by ``--param NAME=VALUE``, or exit 2.

    ``files``, when given, is extended with the files the spec references (to protect them).

    The validated tree has its defaults substituted already, so the resolved (unbound)
    root is bound again with the given values; one session serves both, so no file is
    read or resolved twice.
    """
    from smdl import exit_codes
    from smdl.cli.common import usable
    from smdl.compose.bodies import ROOT_BODY
    from smdl.compose.tree import NotATable, instantiate
    from smdl.runtime.driver import UsageProblem
    from smdl.validate import Session, Source

    session = Session()
    checked = usable(session.validate(Source(path)), path)
    if found is not None:
        found.append(checked)
    spec = checked.spec
    if files is not None:
        files[:] = checked.inputs
    try:
        values = param_values(spec, items)
    except UsageProblem as exc:
        click.echo(f"smdl: {exc}", err=True)
        sys.exit(exit_codes.USAGE)
    body = session.compose.run.load(path, checked.result.text).bodies.get(ROOT_BODY)
    if body is None or body.spec is None:
        click.echo(f"smdl: {path}: cannot bind parameters of this spec", err=True)
        sys.exit(exit_codes.USAGE)
    try:
        return instantiate(body.spec, values)
    except NotATable as exc:
        click.echo(f"smdl: --param {exc.parameter}: {exc}", err=True)
        sys.exit(exit_codes.USAGE)


def param_values(spec, items) -> dict:
    """The ``--param`` values for the root machine ``spec``; UsageProblem says what is wrong
    (an unknown name with the declared ones and a did-you-mean, which executors cannot offer)."""
    from smdl.generate.codegen.rootparams import given_values
    from smdl.rules.diagnostics import name as shown
    from smdl.rules.suggest import Suggester
    from smdl.runtime.driver import UsageProblem

    values = given_values(items)
    declared = list(spec.parameters or {})
    if not declared:
        raise UsageProblem(f"--param: machine `{spec.sm_id}` declares no `[parameters]`; only the root machine's "
                           "parameters can be bound (arguments of a nested machine: `--set PATH.ARGUMENT=VALUE`)")
    suggest = Suggester(declared)
    for key in values:
        if key not in declared:
            known = ", ".join(shown(n) for n in declared)
            raise UsageProblem(f"--param {shown(key)}: machine `{spec.sm_id}` declares no parameter {shown(key)}"
                               f"{suggest.hint(key)} (its parameters: {known})")
    return values
