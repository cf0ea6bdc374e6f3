"""``--check``: compare what a command would write with the file on disk, write nothing."""

from __future__ import annotations

import click

from smdl.exit_codes import FINDINGS, OK
from smdl.language.read import read_regular


def check_file(path: str, data: bytes, action: str = "regenerate it") -> int:
    """0 when ``path`` holds exactly ``data``; else say how it differs and return 1."""
    try:
        current = read_regular(path)
    except OSError as error:
        click.echo(f"smdl: {path}: would be created ({(error.strerror or str(error)).lower()}); run without --check to write it", err=True)
        return FINDINGS
    if current != data:
        click.echo(f"smdl: {path}: out of date with its spec; run the same command without --check to {action}", err=True)
        click.echo(difference(current, data), err=True, nl=False)
        return FINDINGS
    click.echo(f"smdl: {path}: up to date", err=True)
    return OK


def difference(current: bytes, wanted: bytes, limit: int = 20) -> str:
    """The first lines of a unified diff (text files), or a size note (binary files)."""
    try:
        old, new = current.decode("utf-8"), wanted.decode("utf-8")
    except UnicodeDecodeError:
        return f"  (binary files differ: {len(current)} bytes on disk, {len(wanted)} bytes now)\n"
    import difflib

    lines = list(difflib.unified_diff(old.splitlines(), new.splitlines(), "on disk", "now", lineterm="", n=1))
    shown = lines[:limit] + ([f"... {len(lines) - limit} more diff lines"] if len(lines) > limit else [])
    return "".join(f"  {line}\n" for line in shown)


