"""``smdl run --store URL`` and ``--resume RUN_ID|last``: the run store's side of a run."""

from __future__ import annotations

import json
import socket
import sys
from typing import Any

import click

from smdl import exit_codes


def default_robot() -> str:
    return socket.gethostname() or "robot"


def usage(message: str) -> None:
    click.echo(f"smdl: {message}", err=True)
    sys.exit(exit_codes.USAGE)


def open_for_run(url: str, resume: str | None):
    """The store of ``--store URL``, or None (said once) when it cannot be opened: a run goes on
    without its store. A URL no backend takes is a usage error; so is any problem when resuming."""
    from smdl.store import StoreError, is_postgres, open_store, sqlite_path

    try:
        path = url if is_postgres(url) else sqlite_path(url)
    except StoreError as exc:
        usage(str(exc))
    try:
        return open_store(path)
    except StoreError as exc:
        if resume is not None:
            usage(f"--resume: {exc}")
        click.echo(f"smdl: warning: {exc}; the run goes on without its store", err=True)
        return None


def refuse_events_over(events: str, store) -> None:
    """Exit 2 when ``--events`` names the store's own file (or its WAL): writing it would destroy the store."""
    from smdl.fileio import same_file

    path = getattr(store, "path", None)  # a database on a server has no file to overwrite
    if path is not None and same_file(events, [path, path + "-wal", path + "-shm"]) is not None:
        store.close()
        usage(f"--events {events!r} is the run store's own file: refusing to overwrite it")


def resume_point(store, wanted: str, sm_id: str, robot: str, digest: str | None, force: bool, table) -> tuple:
    """``(old run, state to enter, userdata)`` for ``--resume``, or exit 2 saying why not."""
    from smdl.store import StoreError

    try:
        if wanted == "last":
            every = store.runs(robot=robot, sm_id=sm_id)
            taken = {run.resumed_from for run in every}  # a run resumed once is not resumed by `last` again
            runs = [run for run in every if run.result != "FINISHED" and run.run_id not in taken]
            if not runs:
                usage(f"--resume last: the store has no unfinished or failed run of machine `{sm_id}` "
                      f"on robot {robot!r}")
            old = runs[0]
        else:
            old = store.run(wanted)
            if old is None:
                usage(f"--resume {wanted}: no such run in the store")
        checkpoint = store.checkpoint(old.run_id)
    except StoreError as exc:
        usage(f"--resume: {exc}")
    if old.result == "FINISHED":
        usage(f"--resume {old.run_id}: that run finished with the success outcome `{old.outcome}`; "
              "there is nothing to resume")
    if old.sm_id != sm_id:
        usage(f"--resume {old.run_id}: that run is of machine `{old.sm_id}`, not `{sm_id}`")
    if old.spec_sha256 != digest:
        what = (f"the spec has changed since run {old.run_id} (its machine's sha256 was {old.spec_sha256 or 'not stored'}, "
                f"now {digest})")
        if not force:
            usage(f"--resume: {what}; --force resumes anyway when the state still exists")
        click.echo(f"smdl: warning: {what}; resuming anyway (--force)", err=True)
    if checkpoint is None:
        usage(f"--resume {old.run_id}: the store holds no checkpoint of that run")
    if checkpoint.unsaved:
        keys = ", ".join(f"`{key}`" for key in checkpoint.unsaved)
        if not force:
            usage(f"--resume {old.run_id}: its checkpoint is partial: userdata {keys} could not be stored as JSON; "
                  "--force resumes without them")
        click.echo(f"smdl: warning: resuming without userdata {keys}, which could not be stored (--force)", err=True)
    if len(checkpoint.paths) != 1 or not checkpoint.paths[0]:
        shown = ", ".join("/".join(path) for path in checkpoint.paths) or "none"
        usage(f"--resume {old.run_id}: its checkpoint names {len(checkpoint.paths)} running states ({shown}); "
              "smdl writes one path per checkpoint (a concurrence resumes whole)")
    path = tuple(checkpoint.paths[0])
    shown = "/".join(path)
    if hasattr(table, "resume_problem"):  # a composed machine: the path down to the leaf
        problem = table.resume_problem(path)
        if problem is not None:
            usage(f"--resume {old.run_id}: it stopped in state `{shown}`, but {problem}")
    elif path[0] not in table.transitions:
        usage(f"--resume {old.run_id}: it stopped in state `{shown}`, but the spec no longer has state `{path[0]}`")
    elif len(path) != 1:
        usage(f"--resume {old.run_id}: it stopped in state `{shown}`, but state `{path[0]}` is not a nested "
              f"machine now, so `{shown}` is not in it")
    return old, path, checkpoint.userdata


def resumed_table(table, path: tuple[str, ...]):
    """``table`` entered at ``path`` instead of its initial state (a flat machine's path is one name)."""
    from smdl.runtime.table import Table

    if hasattr(table, "resumed"):
        return table.resumed(path)
    return Table(table.sm_id, path[0], table.outcomes, table.transitions, table.plan, table.success)


def places(table):
    """Where the transitions of a composed machine lead, for the recorder's checkpoints (None: flat)."""
    from smdl.store.recorder import Places

    root = getattr(table, "root", None)
    if root is None:
        return None
    machines = {node.path: frozenset(node.table.transitions) for node in root.walk()}
    concurrences = frozenset(inner.path for node in root.walk() for outer in node.concurrences.values()
                             for inner in outer.walk())
    return Places(machines, concurrences, table.start)


def merged_userdata(stored: dict[str, Any], given: str | None) -> str:
    """The stored userdata with ``--userdata`` entries over it, as the JSON ``RunOptions`` takes."""
    from smdl.runtime.driver import parse_userdata

    try:
        extra = parse_userdata(given)
    except Exception as exc:  # noqa: BLE001 -- UsageProblem and its kin: say it
        usage(str(exc))
    return json.dumps({**stored, **extra})


def recording(runner, store, robot: str, ends, digest: str | None, spec_path: str, resumed_from: str | None,
              where=None):
    """``runner`` writing its run into ``store`` (and the recorder, to close after the run);
    ``where``: a composed machine's :func:`places`."""
    from smdl.runtime.events import EventWriter, fan_out
    from smdl.runtime.table import Userdata
    from smdl.store.recorder import Recorder

    holder: list[Recorder] = []

    def run(table, board, on_event, chosen, settings):
        shared = board if isinstance(board, Userdata) else Userdata(board)
        # with --events (and no progress line) the run's sink is the events file's writer: its lines are the bodies
        lines = on_event if isinstance(on_event, EventWriter) else None
        recorder = Recorder(store, shared, robot, frozenset(ends), digest, spec_path, resumed_from, sys.stderr,
                            where, lines)
        holder.append(recorder)
        settings.save_state = recorder.save_now  # the mas bridge: save_current_state() writes a checkpoint
        return runner(table, shared, fan_out(on_event, recorder), chosen, settings)

    return run, holder
