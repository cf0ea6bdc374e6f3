"""Positions in TOML text for the few key paths that findings name.

Indexing a whole file costs about as much as parsing it, so a finding's key is located
by a targeted search instead: a key path can only be written in the root table, in the
bodies of the tables of its prefixes (``[state_descriptions]``,
``[state_descriptions.A]`` ...) or in the headers of tables below it. Those headers
are found by regex (they start a line), and only those pieces are scanned, in text
order, so the partial index holds what the full one would for that path.

The search is exact only when a header-like line cannot lie inside a string or an
array: any doubt (multi-line strings, backslashes, array indices in the path, a key
that could be a value) and after a few lookups, the whole text is indexed once.
"""

from __future__ import annotations

import functools
import re

from smdl.language.index import PositionIndex, file_start
from smdl.language.result import suppressed_codes
from smdl.language.toml_lex import basic_string_end
from smdl.rules.diagnostics import FILE

_TARGETED_LOOKUPS = 8
_BARE = re.compile(r"[A-Za-z0-9_-]+\Z")
_VALUE_LIKE = frozenset({"true", "false", "inf", "nan"})
_WS = r"[ \t]*"
# Characters a TOML string can hold only escaped (tab is allowed as it is).
_NEEDS_ESCAPE = re.compile(r"[\x00-\x08\x0a-\x1f\x7f]")
_LITERAL = re.compile(r"'[^'\n]*'")
# A line that can only be a table header: `[` and a key that cannot start a value.
_FIRST_HEADER = re.compile(r"^[ \t]*\[\[?[ \t]*(?!(?:true|false|inf|nan)(?![A-Za-z0-9_-]))[A-Za-z_]", re.M)


class TomlLocator:
    """A lazy :class:`smdl.language.dialects.Locator` over one TOML text tomli accepted."""

    def __init__(self, text: str, document):
        self.text = text
        self.document = document if isinstance(document, dict) else None
        self._full: PositionIndex | None = None
        self._lookups = 0
        self._root: PositionIndex | None = None  # the root table's body, scanned once
        self._root_end: int | None = None
        self._comment_lines: dict | None = None
        # One-line strings only: every line starts outside any string.
        self._lines_alone = '"""' not in text and "'''" not in text
        # No escapes: a quoted key is spelt as its name, so a regex can find it.
        self._no_escapes = "\\" not in text
        self._may_suppress = "smdl:" in text

    def span(self, key, anchor: str):
        key = tuple(key)
        if anchor == FILE or not key:
            return file_start(self.text)
        if self._full is None and self._lookups < _TARGETED_LOOKUPS and self._targetable(key):
            self._lookups += 1
            partial = self._partial(key)
            if partial is not None:
                return partial.span(key, anchor)
        return self.full().span(key, anchor)

    def full(self) -> PositionIndex:
        """The index of the whole text (built once, when targeted search cannot answer)."""
        full = self._full
        if full is None:
            full = self._full = PositionIndex(self.text)
        return full

    def suppressions(self, line: int) -> frozenset:
        if not self._may_suppress:
            return frozenset()
        if self._full is None and self._lines_alone:
            return suppressed_codes(self._line_comment(line))
        return self.full().suppressions(line)

    # -- targeted search ------------------------------------------------------------

    def _targetable(self, key) -> bool:
        if self.document is None or not (self._lines_alone and self._no_escapes):
            return False
        if not all(isinstance(part, str) for part in key):
            return False
        first = key[0]
        if not _BARE.match(first) or first[0] in "0123456789-" or first in _VALUE_LIKE:
            return False  # `[1.5]` or `[true]` alone on a line may be an array entry
        node: object = self.document
        for part in key[:-1]:  # no enclosing path is an array (of tables)
            if not isinstance(node, dict):
                break
            node = node.get(part)
            if isinstance(node, list):
                return False
        return True

    def _partial(self, key):
        """A partial index holding what the full index holds for ``key`` and its prefixes."""
        pieces: dict = {}  # header offset -> scan the table body too
        since = 0  # a table below a longer prefix comes after the first one below a shorter one
        for length in range(1, len(key) + 1):
            prefix = key[:length]
            first_below = self._header(prefix, True, since)
            if first_below is None:
                break  # nothing at or below this prefix, so nothing below longer ones either
            if first_below is False:
                return None
            exact = self._header(prefix, False, first_below)
            if exact is False:
                return None
            pieces.setdefault(first_below, False)
            if exact is not None:
                pieces[exact] = True
            since = first_below
        index = PositionIndex(self.text, scan=False)
        if self._root_may_define(key[0]):
            root = self._root_index()
            index.keys.update(root.keys)
            index.values.update(root.values)
        for offset in sorted(pieces):
            index.scan_piece(offset, 1, body=pieces[offset])
        return index

    def _root_may_define(self, name: str) -> bool:
        """Whether the root table's body (before the first header) may write ``name``."""
        if self._root_end is None:
            match = _FIRST_HEADER.search(self.text)
            self._root_end = match.start() if match else len(self.text)
        return self.text.find(name, 0, self._root_end) >= 0

    def _root_index(self) -> PositionIndex:
        root = self._root
        if root is None:
            root = self._root = PositionIndex(self.text, scan=False)
            root.scan_piece(0, 0)
        return root

    def _header(self, prefix, below: bool, pos: int):
        """Offset of the first header of ``prefix`` from ``pos`` on (``below``: or of a table
        under it); None if there is none, False if one is in doubt."""
        pattern = _header_pattern(prefix, below)
        text = self.text
        while True:
            match = pattern.search(text, pos)
            if match is None:
                return None
            start = match.start()
            line_start = text.rfind("\n", 0, start) + 1
            if not text[line_start:start].strip(" \t"):
                if len(prefix) == 1 and match.group().lstrip("[ \t")[:1] in "\"'":
                    return False  # `["x"]` alone on a line may be an array entry
                return start
            pos = match.end()

    def _line_comment(self, line: int):
        """The comment on ``line`` (from its `#`), or None, in text without multi-line strings."""
        if self._comment_lines is None:
            self._comment_lines = _lines_mentioning(self.text, "smdl:")
        start = self._comment_lines.get(line)
        if start is None:
            return None
        return _comment_in_line(self.text, start)


def _component(name: str) -> str:
    """A regex for every way escape-free TOML can write the key ``name``."""
    forms = []
    if _BARE.match(name):
        forms.append(re.escape(name))
    if not _NEEDS_ESCAPE.search(name):
        if '"' not in name:
            forms.append('"' + re.escape(name) + '"')
        if "'" not in name:
            forms.append("'" + re.escape(name) + "'")
    return "(?:" + "|".join(forms) + ")" if forms else "(?!)"  # (?!): it cannot be written


@functools.lru_cache(maxsize=4096)
def _header_pattern(prefix, below: bool):
    """The compiled regex of a header of ``prefix`` (``below``: or of a table under it), kept: the
    findings of a run name the same few tables in every spec (``[state_descriptions.X]``)."""
    body = (_WS + r"\." + _WS).join(_component(part) for part in prefix)
    if below:
        return re.compile(r"\[\[?" + _WS + body + _WS + r"[.\]]")
    return re.compile(r"\[(?!\[)" + _WS + body + _WS + r"\]")


def _lines_mentioning(text: str, needle: str) -> dict:
    """``{line: offset of the line's start}`` for each line holding ``needle``."""
    lines: dict = {}
    line, counted = 1, 0
    pos = text.find(needle)
    while pos >= 0:
        line += text.count("\n", counted, pos)
        counted = pos
        lines.setdefault(line, text.rfind("\n", 0, pos) + 1)
        pos = text.find(needle, pos + 1)
    return lines


def _comment_in_line(text: str, start: int):
    """The comment of the line at ``start``: the first `#` outside a one-line string."""
    end = text.find("\n", start)
    end = len(text) if end < 0 else end
    pos = start
    while pos < end:
        ch = text[pos]
        if ch == "#":
            return text[pos:end]
        if ch == '"':
            try:
                pos = basic_string_end(text, pos)
            except ValueError:
                return None
        elif ch == "'":
            match = _LITERAL.match(text, pos)
            if match is None:
                return None
            pos = match.end()
        else:
            pos += 1
    return None
