"""``--format json``: one JSON document for the whole run."""

from __future__ import annotations

import json

from smdl.diagnostics import format_key


def diagnostic_dict(d) -> dict:
    return {
        "code": d.code,
        "severity": d.severity,
        "message": d.message,
        "line": d.line,
        "column": d.column,
        "end_line": d.end_line,
        "end_column": d.end_column,
        "key": format_key(d.key),
    }


def format_json(results, summary, color=False) -> str:
    document = {
        "files": [
            {"path": r.path, "diagnostics": [diagnostic_dict(d) for d in sorted(r.diagnostics)]}
            for r in sorted(results, key=lambda r: r.path)
        ],
        "summary": summary.as_dict(),
    }
    return json.dumps(document, indent=2, ensure_ascii=False) + "\n"
