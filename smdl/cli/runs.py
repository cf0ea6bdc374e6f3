"""``smdl runs list|show|import|prune|coverage``: the run store from the command line."""

from __future__ import annotations

import json
import sys
from datetime import datetime, timezone

import click

from smdl import exit_codes
from smdl.cli import CONTEXT
from smdl.store import default_path

STORE_HELP = (f"The run store: sqlite: (the default file in the user's data folder, here {default_path()}), "
              "sqlite:///path/runs.db, a file name, or postgresql://user@host/db (the extra smdl-robot[postgres]).")


def store_option(function):
    return click.option("--store", "url", metavar="URL", default="sqlite:", show_default=True, help=STORE_HELP)(function)


def format_option(function):
    return click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True,
                        help="Output format.")(function)


def fail(message: str):
    click.echo(f"smdl: {message}", err=True)
    sys.exit(exit_codes.USAGE)


def opened(url: str):
    from smdl.store import StoreError, open_store

    try:
        return open_store(url)
    except StoreError as exc:
        fail(str(exc))


def when(stamp: float | None) -> str:
    if stamp is None:
        return "-"
    try:
        return datetime.fromtimestamp(stamp, timezone.utc).strftime("%Y-%m-%d %H:%M:%S")
    except (OverflowError, OSError, ValueError):
        return f"{stamp:g}"


def parse_since(text: str | None) -> float | None:
    """``--since``: seconds since the epoch, or an ISO 8601 date or time (UTC unless it says)."""
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        pass
    try:
        moment = datetime.fromisoformat(text)
    except ValueError:
        fail(f"--since {text!r}: expected an ISO 8601 date or time (2026-12-01, 2026-12-01T08:00) or seconds "
             "since the epoch")
    if moment.tzinfo is None:
        moment = moment.replace(tzinfo=timezone.utc)
    return moment.timestamp()


@click.group(context_settings=CONTEXT)
def runs():
    """Stored runs: list, show, import events files, prune, coverage of a spec.

    The store is written by `smdl run SPEC --store URL` and `smdl runs import`.
    """


@runs.command("list", context_settings=CONTEXT)
@store_option
@click.option("--robot", metavar="R", help="Only this robot's runs.")
@click.option("--sm-id", metavar="S", help="Only runs of this machine.")
@click.option("--result", metavar="R", help="Only runs with this result (FINISHED, FAILED, PREEMPTED, ERROR).")
@click.option("--since", metavar="T", help="Only runs started at or after T (ISO 8601, or seconds since the epoch).")
@click.option("--limit", type=click.IntRange(min=1), metavar="N", help="At most N runs.")
@format_option
def list_runs(url, robot, sm_id, result, since, limit, fmt):
    """The stored runs, newest first."""
    from smdl.store import StoreError

    moment = parse_since(since)
    with opened(url) as store:
        try:
            rows = store.runs(robot=robot, sm_id=sm_id, result=result, since=moment, limit=limit)
        except StoreError as exc:
            fail(str(exc))
    if fmt == "json":
        click.echo(json.dumps([row.as_json() for row in rows], indent=2))
        return
    if not rows:
        click.echo("no runs stored")
        return
    for row in rows:
        ending = row.result if row.finished is not None else f"unfinished, last in {row.state}"
        outcome = f" `{row.outcome}`" if row.outcome else ""
        resumed = f" (resumes {row.resumed_from})" if row.resumed_from else ""
        click.echo(f"{row.run_id}  {when(row.started)}  {row.robot}  {row.sm_id}  {ending}{outcome}{resumed}")


def _load(body: str) -> dict:
    try:
        event = json.loads(body)
    except (ValueError, RecursionError):
        return {}
    return event if isinstance(event, dict) else {}


def summary(store, row) -> dict:
    """One run as ``runs show`` tells it: its row, the trace, time per state, the gaps."""
    events = [_load(body) for _, body in store.events(row.run_id)]
    trace: list[str] = []
    durations: dict[str, float] = {}
    for event in events:
        if event.get("event") == "transition":
            state = event.get("state")
            name = "/".join(event["path"]) if isinstance(event.get("path"), list) else state
            if isinstance(name, str):
                trace.append(name)
                seconds = event.get("duration_s")
                if isinstance(seconds, (int, float)) and not isinstance(seconds, bool):
                    durations[name] = durations.get(name, 0.0) + seconds
    return {**row.as_json(), "events": len(events), "trace": trace, "seconds_per_state": durations,
            "missing": [list(gap) for gap in store.gaps(row.run_id)]}


@runs.command("show", context_settings=CONTEXT)
@click.argument("run_id")
@store_option
@click.option("--events", "show_events", is_flag=True, help="Print the stored events as JSON lines instead.")
@format_option
def show(run_id, url, show_events, fmt):
    """One run: result, outcome, time per state, the trace (RUN_ID `last`: the newest run)."""
    from smdl.store import StoreError

    with opened(url) as store:
        try:
            if run_id == "last":
                newest = store.runs(limit=1)
                row = newest[0] if newest else None
            else:
                row = store.run(run_id)
            if row is None:
                fail(f"no run {run_id!r} in the store")
            if show_events:
                for _, body in store.events(row.run_id):
                    click.echo(body)
                return
            told = summary(store, row)
        except StoreError as exc:
            fail(str(exc))
    if fmt == "json":
        click.echo(json.dumps(told, indent=2))
        return
    click.echo(f"run {row.run_id} of `{row.sm_id}` on {row.robot}")
    click.echo(f"  started   {when(row.started)}")
    click.echo(f"  finished  {when(row.finished)}" if row.finished is not None
               else f"  unfinished (running, or stopped without a `finished` event) in {row.state}")
    if row.result is not None:
        click.echo(f"  result    {row.result}" + (f" with outcome `{row.outcome}`" if row.outcome else ""))
    if row.resumed_from:
        click.echo(f"  resumes   {row.resumed_from}")
    for first, last in told["missing"]:
        click.echo(f"  events {first}-{last} missing" if first != last else f"  event {first} missing")
    if told["seconds_per_state"]:
        click.echo("  time per state:")
        for name, seconds in told["seconds_per_state"].items():
            click.echo(f"    {name}  {seconds:.3f}s")
    click.echo("  trace: " + (" -> ".join(told["trace"]) or "(no step)"))


@runs.command("import", context_settings=CONTEXT)
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@store_option
@click.option("--robot", metavar="NAME", help="The robot the runs are stored under (default: the host name).")
@format_option
def import_files(files, url, robot, fmt):
    """Store the events files FILE... (idempotent: an event already stored is counted, not stored again).

    Exit codes: 0 every line stored or already there, 1 lines rejected or conflicting, 2 a file
    or the store could not be read.
    """
    from smdl.cli.run_store import default_robot
    from smdl.store import IngestReport, StoreError

    robot = robot or default_robot()
    total = IngestReport()
    answers = []
    with opened(url) as store:
        for name in files:
            try:
                with open(name, "rb") as handle:
                    report = store.ingest(handle, robot)
            except OSError as exc:
                fail(f"cannot read {name}: {exc.strerror or exc}")
            except StoreError as exc:
                fail(str(exc))
            total.add(report)
            answers.append({"file": name, **report.as_json()})
            if fmt == "text":
                click.echo(f"{name}: {report.stored} stored, {report.duplicates} already stored, "
                           f"{report.conflicts} conflicting, {len(report.rejected)} rejected")
                for number, reason in report.rejected:
                    click.echo(f"{name}:{number}: rejected: {reason}")
    if fmt == "json":
        click.echo(json.dumps(answers, indent=2))
    sys.exit(exit_codes.FINDINGS if total.rejected or total.conflicts else exit_codes.OK)


@runs.command("prune", context_settings=CONTEXT)
@store_option
@click.option("--older-than", type=click.FloatRange(min=0), metavar="DAYS",
              help="Delete finished runs that started more than DAYS days ago.")
@click.option("--keep-runs", type=click.IntRange(min=0), metavar="K",
              help="Keep the newest K runs of each robot and machine whatever their age.")
def prune(url, older_than, keep_runs):
    """Delete old finished runs (runs still going are never deleted)."""
    from smdl.store import StoreError

    if older_than is None and keep_runs is None:
        fail("runs prune needs --older-than DAYS, --keep-runs K or both")
    with opened(url) as store:
        try:
            deleted = store.prune(older_than, keep_runs)
        except StoreError as exc:
            fail(str(exc))
    click.echo(f"deleted {deleted} run(s)")


@runs.command("coverage", context_settings=CONTEXT)
@click.argument("spec", type=click.Path(dir_okay=False))
@store_option
@click.option("--since", metavar="T", help="Only runs started at or after T (ISO 8601, or seconds since the epoch).")
@format_option
@click.option("--diagram", metavar="OUT.svg",
              help="Also draw SPEC (nested machines too) with each transition's count and the ones never taken dashed "
                   "(SVG, PNG or PDF by the extension; needs Graphviz' dot).")
def coverage(spec, url, since, fmt, diagram=None):
    """Which transitions of SPEC's root machine the stored runs of its `sm_id` took, how often, and which never."""
    from smdl.cli.common import load_valid
    from smdl.runtime.machine import table_of
    from smdl.store import StoreError
    from smdl.store.stats import machine_stats

    moment = parse_since(since)
    checked = load_valid(spec)
    if diagram is not None:
        shape = diagram_format(diagram, checked)
    table = table_of(checked.spec)
    with opened(url) as store:
        try:
            stats = machine_stats(store, table.sm_id, since=moment)
        except StoreError as exc:
            fail(str(exc))
    if diagram is not None:
        everywhere = {key: count for key, count in stats.taken.items() if isinstance(key[1], str)}
        draw_coverage(checked, everywhere, stats.runs, diagram, shape)
    edges = [{**edge, "taken": stats.taken.get(((edge["source"],), edge["name"]), 0)} for edge in table.structure()]
    taken = sum(1 for edge in edges if edge["taken"])
    if fmt == "json":
        click.echo(json.dumps({"sm_id": table.sm_id, "runs": stats.runs, "transitions": len(edges), "taken": taken,
                               "edges": edges}, indent=2))
        return
    click.echo(f"{table.sm_id}: {taken} of {len(edges)} transition(s) taken in {stats.runs} stored run(s)")
    for edge in edges:
        mark = f"{edge['taken']:>6}" if edge["taken"] else " never"
        click.echo(f"{mark}  {edge['source']} --{edge['name']}--> {edge['target']}")


def diagram_format(output: str, checked) -> str:
    """The format of ``--diagram OUT`` by its extension (svg, png or pdf), or exit 2."""
    import os

    from smdl.generate.diagram import EXTENSIONS, GRAPHVIZ_FORMATS

    shape = EXTENSIONS.get(os.path.splitext(output)[1].lower())
    if shape not in GRAPHVIZ_FORMATS:
        fail(f"--diagram {output}: name an .svg, .png or .pdf file")
    clash = checked.clash(output)
    if clash:
        fail(f"--diagram: refusing to write over `{clash}`, a file of the spec: choose another file")
    return shape  # type: ignore[return-value]


def draw_coverage(checked, counts, runs: int, output: str, shape: str) -> None:
    """Write the coverage diagram (atomically), or exit 2 saying why not."""
    from smdl.fileio import write_atomic
    from smdl.generate.diagram import render
    from smdl.generate.diagram.compose import build
    from smdl.generate.diagram.coverage import with_coverage
    from smdl.generate.diagram.graphviz import GraphvizError

    graph = with_coverage(build(checked.spec, checked.results, lint=False), counts, runs)
    try:
        data = render(graph, shape)
    except GraphvizError as error:
        fail(str(error))
    try:
        write_atomic(output, data)
    except OSError as error:
        fail(f"cannot write {output}: {error.strerror or error}")
    click.echo(f"smdl: wrote {output}", err=True)
