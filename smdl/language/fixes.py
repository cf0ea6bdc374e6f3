"""Fixes made concrete: the wants of a :class:`smdl.rules.fixes.Fix` become text edits.

Called by :func:`smdl.language.result.locate` when a finding gets its position. A
:class:`~smdl.rules.fixes.Rename` replaces the token at its key path, which must spell the
old name (bare, in double or single quotes), by the new name in the same style of quoting
(double quotes when the new name cannot be written that way); an
:class:`~smdl.rules.fixes.Insert` adds a line after a TOML table's ``[header]``. When the
text is not spelt as expected (an escape, a form the locator does not point into, a table
without a header), the finding keeps no fix: a fix never guesses.
"""

from __future__ import annotations

import re
from bisect import bisect_right

from smdl.rules.diagnostics import HEADER, format_key, quote
from smdl.rules.fixes import Edit, Insert, Rename, overlaps, relative

_TOML_BARE = re.compile(r"[A-Za-z0-9_-]+")
_YAML_PLAIN = re.compile(r"[A-Za-z_][A-Za-z0-9_./-]*")
# Plain YAML words that would not read back as strings (YAML 1.1 and 1.2).
_YAML_WORDS = frozenset("y n yes no on off true false null".split())


class Lines:
    """Offsets of line starts of one text, to turn 1-based line:column into offsets and back."""

    def __init__(self, text: str):
        self.text = text
        self.starts = [0] + [m.end() for m in re.finditer("\n", text)]

    def offset(self, line: int, column: int) -> int:
        if line < 1 or line > len(self.starts):
            return -1
        return self.starts[line - 1] + column - 1

    def position(self, offset: int):
        line = bisect_right(self.starts, offset)
        return line, offset - self.starts[line - 1] + 1


def resolve(diagnostic, locator, text: str, dialect: str, lines: Lines | None = None):
    """``diagnostic`` with its fix's edits filled in, or with no fix when one cannot be made safely."""
    fix = diagnostic.fix
    if not fix or fix.edits:
        return diagnostic
    lines = lines or Lines(text)
    edits: list = []
    for want in fix.wants:
        edit = _edit(diagnostic, want, locator, text, dialect, lines)
        if edit is None or any(overlaps(edit, other) for other in edits):
            return diagnostic._replace(fix=())
        edits.append(edit)
    return diagnostic._replace(fix=fix._replace(edits=tuple(edits)))


def _edit(diagnostic, want, locator, text, dialect, lines):
    key = relative(diagnostic.key, want.up, want.tail)
    if isinstance(want, Rename):
        if want.up == 0 and not want.tail and want.anchor is None:
            span = (diagnostic.line, diagnostic.column, diagnostic.end_line, diagnostic.end_column)
        else:
            span = locator.span(key, want.anchor or diagnostic.anchor)
        start, end = lines.offset(span[0], span[1]), lines.offset(span[2], span[3])
        if start < 0 or end < start:
            return None
        new = respell(text[start:end], want.old, want.new, dialect)
        if new is None:
            return None
        return Edit(start, end, new, *span)
    if isinstance(want, Insert) and dialect == "toml":
        return insert_after_header(key, want, locator, text, lines)
    return None


def respell(token: str, old: str, new: str, dialect: str):
    """``new`` written as ``token`` writes ``old``, or None when ``token`` does not spell ``old``."""
    yaml = dialect == "yaml"
    if token == old:
        plain = _YAML_PLAIN.fullmatch(new) and new.lower() not in _YAML_WORDS if yaml else _TOML_BARE.fullmatch(new)
        return new if plain else quote(new)
    if token == quote(old) or (token == f'"{old}"' and "\\" not in old and '"' not in old):
        return quote(new)
    single = "'" + (old.replace("'", "''") if yaml else old) + "'"
    if token == single and "\n" not in old:
        if yaml:
            return "'" + new.replace("'", "''") + "'" if "\n" not in new else quote(new)
        return f"'{new}'" if "'" not in new and "\n" not in new and new.isprintable() else quote(new)
    return None


def insert_after_header(key, want, locator, text, lines):
    """A line after the table's ``[header]`` line; None when the table has no header of its own."""
    span = locator.span(key, HEADER)
    start, end = lines.offset(span[0], span[1]), lines.offset(span[2], span[3])
    if start < 0 or end <= start:
        return None
    header = text[start:end]
    if not (header.startswith("[") and not header.startswith("[[") and header.endswith("]")):
        return None
    if header[1:-1].strip() != format_key(key):
        return None
    name = want.line.split("=")[0].strip()
    there = locator.span(key + (name,), "key")
    at = lines.offset(there[0], there[1])
    if text[at : at + len(name)] == name and text[at + len(name) : at + len(name) + 1] in (" ", "\t", "="):
        return None  # the table sets it already (to another value): that is another mistake
    newline = text.find("\n", end)
    if text[end:newline if newline >= 0 else len(text)].strip() not in ("",) and not text[end:].lstrip(" \t").startswith("#"):
        return None  # something other than a comment after the header
    eol = "\r\n" if newline > 0 and text[newline - 1] == "\r" else "\n"
    if newline < 0:
        at, new = len(text), eol + want.line
    else:
        at, new = newline + 1, want.line + eol
    line, column = lines.position(at)
    return Edit(at, at, new, line, column, line, column)
