"""Parsing, whatever the dialect: a by-name entry point.

Each dialect (:mod:`smdl.language.dialects`) parses its own text and reports its syntax errors
under SM002 (:data:`smdl.rules.gates.SYNTAX`), at the parser's line and column; this module
only dispatches.
"""

from __future__ import annotations


def parse(text: str, dialect=None):
    """Parse ``text`` in ``dialect`` (TOML by default): ``(document | None, diagnostics)``."""
    if dialect is None:
        from smdl.language.dialects import default

        dialect = default()
    return dialect.parse(text)
