"""``--format text``: ``path:line:col: CODE message``, one line a finding.

Each related location follows on its own indented line: ``    path:line:col: note: message``.
"""

from __future__ import annotations

from smdl.report import display_path, ordered
from smdl.rules.diagnostics import printable


def format_text(results, summary, color=False) -> str:
    style = _styler() if color else None
    lines = []
    for result, d in ordered(results):
        where = f"{_one_line(display_path(result.path))}:{d.line}:{d.column}:"
        if style:
            where = style(where, bold=True)
            code = style(d.code, fg="red" if d.severity == "error" else "yellow", bold=True)
        else:
            code = d.code
        lines.append(f"{where} {code} {_one_line(d.message)}")
        for path, line, column, message in d.related:
            note = style("note:", fg="cyan") if style else "note:"
            lines.append(f"    {_one_line(display_path(path))}:{line}:{column}: {note} {_one_line(message)}")
    return "\n".join(lines) + ("\n" if lines else "")


def _one_line(message: str) -> str:
    return printable(message)


def _styler():
    import click  # only on a terminal, where its import time does not matter

    return click.style
