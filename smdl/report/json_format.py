"""``--format json``: one JSON document for the whole run (always valid UTF-8)."""

from __future__ import annotations

import json

from smdl.report import display_path
from smdl.rules.diagnostics import format_key


def diagnostic_dict(d) -> dict:
    found = {
        "code": d.code,
        "severity": d.severity,
        "message": d.message,
        "line": d.line,
        "column": d.column,
        "end_line": d.end_line,
        "end_column": d.end_column,
        "key": format_key(d.key),
        "related": [
            {"path": display_path(path), "line": line, "column": column, "message": message}
            for path, line, column, message in d.related
        ],
    }
    if d.fix and d.fix.edits:  # only on a finding that has a fix: documents without one are as before
        found["fix"] = {
            "message": d.fix.message,
            "safety": d.fix.safety,
            "edits": [
                {"line": e.line, "column": e.column, "end_line": e.end_line, "end_column": e.end_column, "new_text": e.new}
                for e in d.fix.edits
            ],
        }
    return found


def format_json(results, summary, color=False) -> str:
    document = {
        "files": [
            {"path": display_path(r.path), "diagnostics": [diagnostic_dict(d) for d in sorted(r.diagnostics)]}
            for r in sorted(results, key=lambda r: r.path)
        ],
        "summary": summary.as_dict(),
    }
    return dumps(document)


def dumps(document) -> str:
    """JSON text that is valid UTF-8: any lone surrogate left in a string is written as an escape."""
    text = json.dumps(document, indent=2, ensure_ascii=False) + "\n"
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        text = json.dumps(document, indent=2, ensure_ascii=True) + "\n"
    return text
