"""``--format github``: GitHub Actions workflow commands, one annotation a finding.

GitHub shows only the first 10 annotations of each level per step, so errors come
before warnings. Values are escaped as the Actions toolkit does: data ``%``, CR, LF;
properties additionally ``:`` and ``,``. Related locations become ``note:`` lines of
the annotation's message.
"""

from __future__ import annotations

from smdl.report import display_path, ordered
from smdl.rules.diagnostics import printable


def escape_data(text: str) -> str:
    return text.replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")


def escape_property(text: str) -> str:
    return escape_data(text).replace(":", "%3A").replace(",", "%2C")


def format_github(results, summary, color=False) -> str:
    pairs = ordered(results)
    pairs.sort(key=lambda pair: pair[1].severity != "error")  # stable: errors first
    lines = []
    for result, d in pairs:
        level = "error" if d.severity == "error" else "warning"
        props = ",".join(
            f"{k}={escape_property(str(v))}"
            for k, v in (
                ("file", printable(display_path(result.path))),
                ("line", d.line),
                ("col", d.column),
                ("endLine", d.end_line),
                ("endColumn", d.end_column),
                ("title", f"smdl ({d.code})"),
            )
        )
        message = printable(d.message) + "".join(
            f"\nnote: {printable(display_path(path))}:{line}:{column}: {printable(text)}" for path, line, column, text in d.related
        )
        lines.append(f"::{level} {props}::{escape_data(message)}")
    return "\n".join(lines) + ("\n" if lines else "")
