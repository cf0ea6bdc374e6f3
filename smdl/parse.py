"""Stage 2: parse TOML text with tomli, the single source of truth for values.

Syntax errors (and nesting too deep for the parser) become SM002 diagnostics at
the parser's line and column.
"""

from __future__ import annotations

import re

import tomli

from smdl.diagnostics import ERROR, FILE, VALUE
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

_POSITION_SUFFIX = re.compile(r"\s*\(at (?:line \d+, column \d+|end of document)\)$")


def parse(text: str):
    """Parse ``text``: ``(document | None, diagnostics)``."""
    try:
        return tomli.loads(text), []
    except tomli.TOMLDecodeError as exc:
        line, column = _error_position(exc, text)
        message = _POSITION_SUFFIX.sub("", getattr(exc, "msg", None) or str(exc))
        position = (line, column, line, column + 1)
        return None, [SYNTAX(f"TOML syntax error: {_sentence(message)}", anchor=VALUE, position=position)]
    except RecursionError:
        message = "TOML syntax error: arrays or inline tables are nested too deeply to read"
        return None, [SYNTAX(message, anchor=FILE, position=(1, 1, 1, 1))]


def _error_position(exc, text: str):
    line = getattr(exc, "lineno", None)
    column = getattr(exc, "colno", None)
    if not line or not column:
        return 1, 1
    # tomli reports "end of document" one past the last character; keep it inside the file.
    lines = text.split("\n")
    line = min(line, len(lines))
    column = min(column, len(lines[line - 1]) + 1)
    return line, column


def _sentence(message: str) -> str:
    message = message.rstrip(".")
    return message[:1].lower() + message[1:] if message[:1].isupper() and message[1:2].islower() else message
