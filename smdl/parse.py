"""Parsing, whatever the dialect: the SM002 rule and a by-name entry point.

Each dialect (:mod:`smdl.dialects`) parses its own text and reports its syntax errors
under SM002, at the parser's line and column; this module only defines the rule and
dispatches.
"""

from __future__ import annotations

from smdl.diagnostics import ERROR
from smdl.rules import define

SYNTAX = define(
    "SM002",
    "toml-syntax",
    ERROR,
    "TOML syntax error",
    """
    The file is not valid TOML, so nothing else in it can be checked. The position is
    the parser's; common causes are a missing quote, a key defined twice and a table
    header written twice.

    Bad:
        sm_id = "pick_and_place
        states = ["A"]

    Good:
        sm_id = "pick_and_place"
        states = ["A"]
    """,
)


def parse(text: str, dialect=None):
    """Parse ``text`` in ``dialect`` (TOML by default): ``(document | None, diagnostics)``."""
    if dialect is None:
        from smdl.dialects import default

        dialect = default()
    return dialect.parse(text)
