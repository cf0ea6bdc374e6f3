"""``--format sarif``: SARIF 2.1.0, as GitHub code scanning reads it."""

from __future__ import annotations

import json
import os

from smdl import __version__
from smdl.report import ordered
from smdl.rules import all_rules, explanation_sections

SCHEMA_URI = "https://json.schemastore.org/sarif-2.1.0.json"
INFORMATION_URI = "https://pypi.org/project/smdl/"
_LEVEL = {"error": "error", "warning": "warning"}


def sarif_rules() -> list:
    rules = []
    for rule in all_rules():
        parts = explanation_sections(rule)
        help_text = parts["text"]
        if parts["bad"]:
            help_text += "\n\nBad:\n" + parts["bad"]
        if parts["good"]:
            help_text += "\n\nGood:\n" + parts["good"]
        rules.append(
            {
                "id": rule.code,
                "name": rule.name,
                "shortDescription": {"text": rule.summary},
                "fullDescription": {"text": parts["text"] or rule.summary},
                "help": {"text": help_text or rule.summary},
                "defaultConfiguration": {"level": _LEVEL[rule.severity]},
                "properties": {"tags": ["state-machine"]},
            }
        )
    return rules


def artifact_uri(path: str) -> str:
    """A relative URI with forward slashes where the path is under the working directory."""
    if os.path.isabs(path):
        try:
            relative = os.path.relpath(path)
        except ValueError:
            relative = path
        if not relative.startswith(".."):
            path = relative
        else:
            return "file://" + path.replace(os.sep, "/")
    path = path.replace(os.sep, "/")
    while path.startswith("./"):
        path = path[2:]
    from urllib.parse import quote

    return quote(path, safe="/")


def format_sarif(results, summary, color=False) -> str:
    rules = sarif_rules()
    rule_index = {rule["id"]: i for i, rule in enumerate(rules)}
    sarif_results = []
    for result, d in ordered(results):
        sarif_results.append(
            {
                "ruleId": d.code,
                "ruleIndex": rule_index[d.code],
                "level": _LEVEL[d.severity],
                "message": {"text": d.message},
                "locations": [
                    {
                        "physicalLocation": {
                            "artifactLocation": {"uri": artifact_uri(result.path)},
                            "region": {
                                "startLine": d.line,
                                "startColumn": d.column,
                                "endLine": max(d.end_line, d.line),
                                "endColumn": max(d.end_column, 1),
                            },
                        }
                    }
                ],
            }
        )
    document = {
        "$schema": SCHEMA_URI,
        "version": "2.1.0",
        "runs": [
            {
                "tool": {
                    "driver": {
                        "name": "smdl",
                        "version": __version__,
                        "semanticVersion": __version__,
                        "informationUri": INFORMATION_URI,
                        "rules": rules,
                    }
                },
                "columnKind": "unicodeCodePoints",
                "results": sarif_results,
            }
        ],
    }
    return json.dumps(document, indent=2, ensure_ascii=False) + "\n"
