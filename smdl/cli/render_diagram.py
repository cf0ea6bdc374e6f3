"""``smdl render diagram``: option parsing; the work is :func:`execute`."""

from __future__ import annotations

import os
import sys
from typing import NamedTuple

import click

from smdl.cli.drift import check_file
from smdl.exit_codes import OK, USAGE
from smdl.generate.diagram import EXTENSIONS, FORMATS
from smdl.generate.diagram.layout import ENGINES


class Options(NamedTuple):
    spec: str
    output: str = "-"
    format: str | None = None
    rankdir: str = "auto"
    lint: bool = True
    check: bool = False
    engine: str = "auto"
    parent: str | None = None
    depth: int | None = None


@click.command()
@click.argument("spec", type=click.Path(dir_okay=False))
@click.option("-o", "--output", default="-", show_default=True, metavar="FILE|-", help="Where to write the diagram; - is standard output.")
@click.option("--format", "-f", "format_", type=click.Choice([*FORMATS]), help="Output format; default: from the extension of -o (.dot .gv .svg .png .pdf .mmd .md), else dot.")
@click.option("--rankdir", type=click.Choice(["auto", "LR", "TB"]), default="auto", show_default=True,
              help="Layout direction: left to right, top to bottom, or auto: left to right unless the machine is a long chain.")
@click.option("--lint/--no-lint", default=True, show_default=True, help="Mark unreachable, trapped and undefined states and edges, with a legend.")
@click.option("--check", is_flag=True, help="Write nothing; exit 1 when FILE differs from what would be drawn now.")
@click.option("--engine", type=click.Choice(list(ENGINES)), default="auto", show_default=True,
              help="Graphviz layout: auto chooses by size (dot, then dot-fast, then sfdp for big machines).")
@click.option("--parent", metavar="FILE", help="Draw SPEC merged over this parent spec (legacy YAML children).")
@click.option("--depth", type=click.IntRange(min=0), metavar="N",
              help="Draw nested machines and concurrences deeper than N levels as single boxes (default: all levels).")
def diagram(spec, output, format_, rankdir, lint, check, engine, parent, depth):
    """Draw the state diagram of SPEC.

    A spec with errors is drawn with its problems marked (its findings are printed on
    stderr); a file that cannot be read as a spec (TOML or legacy YAML) cannot be drawn. SVG, PNG and PDF need the
    Graphviz `dot` program.

    Exit codes: 0 written (or, with --check, up to date), 1 --check found FILE out of
    date, 2 usage, IO, unreadable spec or missing Graphviz.
    """
    sys.exit(execute(Options(spec, output, format_, rankdir, lint, check, engine, parent, depth)))


def output_format(options: Options):
    """The format to write: ``--format``, else the output's extension, else DOT; or an error text."""
    if options.format:
        return options.format, None
    if options.output == "-":
        return "dot", None
    extension = os.path.splitext(options.output)[1].lower()
    if extension in EXTENSIONS:
        return EXTENSIONS[extension], None
    known = " ".join(sorted(EXTENSIONS))
    return None, f"cannot tell the format from `{options.output}`: use --format, or one of the extensions {known}"


def execute(options: Options) -> int:
    """Draw (or check) one diagram; returns the exit code."""
    fmt, problem = output_format(options)
    if problem:
        return _fail(problem)
    if options.check and options.output == "-":
        return _fail("--check needs the file to compare with: -o FILE")
    from smdl.validate import clash as input_clash

    if not options.check:
        if input_clash(options.output, [options.spec, options.parent]):
            return _fail(f"refusing to write the diagram over its spec `{options.spec}`: choose another -o FILE")
    from smdl.cli.common import check, print_diagnostics

    checked = check(options.spec, options.parent)
    result = checked.result
    if result.spec is None:
        print_diagnostics(result)
        if not result.errors and result.document is not None:
            return _fail(f"{options.spec} is a library of machines (only `[machines]`): it has no root machine to draw")
        if options.parent and any(other.path == options.parent for other in result.others):
            return _fail(f"{options.spec} cannot be drawn: its parent spec {options.parent} has errors")
        return _fail(f"{options.spec} cannot be drawn: it could not be read as a spec")
    if result.diagnostics:
        print_diagnostics(result)
    if any(d.code == "SM129" for r in (result, *result.others) for d in r.diagnostics):
        from smdl.checks.depth import MAX_DEPTH

        return _fail(f"{options.spec} cannot be drawn: its machines and concurrences nest more than {MAX_DEPTH} "
                     "levels deep (SM129)")
    if not options.check:
        clash = checked.clash(options.output)
        if clash:
            return _fail(f"refusing to write the diagram over `{clash}`, a file the spec references: choose another -o FILE")
    from smdl.generate.diagram import render
    from smdl.generate.diagram.graphviz import GraphvizError

    graph = _graph(result, options)
    try:
        data = render(graph, fmt, options.engine)
    except GraphvizError as error:
        return _fail(str(error))
    if options.check:
        return check_file(options.output, data, "redraw it")
    return _write(options.output, data)


def _graph(result, options: Options):
    """The picture of a validated spec, its findings (and its referenced files') marked."""
    from smdl.generate.diagram.compose import build

    return build(result.spec, [result, *result.others], lint=options.lint, rankdir=options.rankdir, depth=options.depth)


def _write(path: str, data: bytes) -> int:
    if path == "-":
        stream = sys.stdout.buffer if hasattr(sys.stdout, "buffer") else None
        if stream is None:  # a text-only stream (tests): text formats only reach here decoded
            sys.stdout.write(data.decode("utf-8", "replace"))
        else:
            stream.write(data)
            stream.flush()
        return OK
    from smdl.fileio import write_atomic

    try:
        write_atomic(path, data)
    except OSError as error:
        return _fail(f"cannot write {path}: {error.strerror}")
    click.echo(f"smdl: wrote {path}", err=True)
    return OK


def _fail(message: str) -> int:
    click.echo(f"smdl: {message}", err=True)
    return USAGE
