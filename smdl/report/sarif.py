"""``--format sarif``: SARIF 2.1.0, as GitHub code scanning reads it.

Artifact URIs are relative to the working directory where the file is under it,
else (an absolute path elsewhere, or ``../x.toml``) ``file://`` URIs; both are percent-encoded from the file name's bytes, so
spaces, ``#``, ``%``, non-ASCII and non-UTF-8 names all give valid URIs.
"""

from __future__ import annotations

import os

from smdl import __version__
from smdl.report import ordered, path_bytes
from smdl.report.json_format import dumps
from smdl.rules import all_rules, explanation_sections

SCHEMA_URI = "https://json.schemastore.org/sarif-2.1.0.json"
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
    """A relative URI with forward slashes under the working directory, else a ``file://`` URI.

    A relative path that climbs out of the working directory (``../x.toml``) is written as
    the ``file://`` URI of the file too: code scanning resolves a relative URI against the
    repository root, where ``../x.toml`` names no file of the repository.
    """
    if not os.path.isabs(path) and os.pardir in path.replace(os.sep, "/").split("/"):
        path = os.path.normpath(path)  # `specs/../x.toml` is `x.toml`
        if path.replace(os.sep, "/").split("/", 1)[0] == os.pardir:
            path = os.path.abspath(path)
    if os.path.isabs(path):
        try:
            relative = os.path.relpath(path)
        except ValueError:  # another drive on Windows
            relative = os.pardir
        if relative.split(os.sep, 1)[0] == os.pardir:
            return _file_uri(path)
        path = relative
    path = path.replace(os.sep, "/")
    while path.startswith("./"):
        path = path[2:]
    from urllib.parse import quote  # only when SARIF is written

    return quote(path_bytes(path), safe="/")


def _file_uri(path: str) -> str:
    path = path.replace(os.sep, "/")
    if not path.startswith("/"):
        path = "/" + path  # C:/x -> /C:/x
    from urllib.parse import quote

    return "file://" + quote(path_bytes(path), safe="/:")


def _region(line: int, column: int, end_line: int = 0, end_column: int = 0) -> dict:
    region = {"startLine": max(line, 1), "startColumn": max(column, 1)}
    if end_line or end_column:
        region["endLine"] = max(end_line, line, 1)
        region["endColumn"] = max(end_column, 1)
    return region


def _location(path: str, region: dict) -> dict:
    return {"physicalLocation": {"artifactLocation": {"uri": artifact_uri(path)}, "region": region}}


def sarif_result(result, d, rule_index) -> dict:
    entry = {
        "ruleId": d.code,
        "ruleIndex": rule_index[d.code],
        "level": _LEVEL[d.severity],
        "message": {"text": d.message},
        "locations": [_location(result.path, _region(d.line, d.column, d.end_line, d.end_column or 1))],
    }
    if d.related:
        entry["relatedLocations"] = [
            {"id": i, **_location(path, _region(line, column)), "message": {"text": message}}
            for i, (path, line, column, message) in enumerate(d.related)
        ]
    return entry


def format_sarif(results, summary, color=False) -> str:
    rules = sarif_rules()
    rule_index = {rule["id"]: i for i, rule in enumerate(rules)}
    document = {
        "$schema": SCHEMA_URI,
        "version": "2.1.0",
        "runs": [
            {
                "tool": {"driver": {"name": "smdl", "version": __version__, "semanticVersion": __version__, "rules": rules}},
                "columnKind": "unicodeCodePoints",
                "results": [sarif_result(result, d, rule_index) for result, d in ordered(results)],
            }
        ],
    }
    return dumps(document)
