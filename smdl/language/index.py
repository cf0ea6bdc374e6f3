"""The TOML position index: key path -> where it is written in the text.

tomli gives values but no positions, so this module scans the same text once more
and records, for every key path, the span of its key, of its value and of its table
header. It is part of the TOML dialect (:mod:`smdl.language.dialects.toml`), used only when a
finding needs a position, and only for text tomli has accepted. The scanner is still
total: on any text it either finishes or stops with what it found, never raising.

Key paths are tuples of keys and array indices, as in the parsed document:
``("state_descriptions", "A", "transitions", "done")``, ``("states", 2)``,
``("list", 0, "x")`` for the first ``[[list]]`` table.
Spans are ``(line, column, end_line, end_column)``: 1-based, in characters, end exclusive.

Strings and scalars are skipped by :mod:`smdl.language.toml_lex` (linear time, bounded memory).
"""

from __future__ import annotations

import re
from array import array
from bisect import bisect_right

import tomli

from smdl.language.result import suppressed_codes
from smdl.language.toml_lex import (
    LITERAL,
    basic_string_end,
    multiline_basic_end,
    multiline_literal_end,
    run_end,
    scalar_end,
)
from smdl.rules.diagnostics import FILE, HEADER, KEY, TABLE, VALUE

_SPACE = re.compile(r"[ \t]*")
_BLANK = re.compile(r"[ \t\r\n]*")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
# Fast paths for the commonest statements: `[a.b.c]` and `key = "text"` / `key = 3`
# (a value that cannot go on: a comment or the end of the line follows).
_SIMPLE_BASIC = re.compile(r'"[^"\\\n]*"')
_SIMPLE_HEADER = re.compile(r"\[([A-Za-z0-9_-]+(?:\.[A-Za-z0-9_-]+)*)\]")
_SIMPLE_PAIR = re.compile(
    r"([A-Za-z0-9_-]+)[ \t]*=[ \t]*(\"[^\"\\\n]*\"(?!\")|'[^'\n]*'(?!')|[A-Za-z0-9_+\-.:]+)(?=[ \t]*(?:#|\r?\n|\Z))"
)


class PositionIndex:
    """Spans of keys, values and table headers of one TOML text.

    Built over the whole text by default; :mod:`smdl.language.dialects.toml_locator` builds
    partial ones over a few pieces (``scan=False`` and :meth:`scan_piece`).
    """

    def __init__(self, text: str, scan: bool = True):
        self.text = text
        # Line start offsets, 8 bytes a line (a list of ints costs 36).
        self._line_starts = array("q", _line_ends(text)) if scan else None
        self.keys: dict = {}
        self.values: dict = {}
        self.headers: dict = {}
        self.comments: dict = {}  # line -> comment text (from the `#`); full scans only
        if scan:
            self.scan_piece(0, None, record_comments=True)

    def scan_piece(self, start: int, headers, record_comments: bool = False, body: bool = True) -> None:
        """Scan from ``start``; stop before header number ``headers + 1`` (None: never stop).

        Text this scanner does not follow (text tomli rejected, or a form it misses) ends
        the piece early: lookups then fall back to enclosing keys, then to the start of the file.
        """
        try:
            _Scanner(self, record_comments).run(start, headers, body)
        except (IndexError, ValueError, RecursionError):
            pass

    # -- lookups ----------------------------------------------------------------

    def span(self, key, anchor: str = KEY):
        """Best span for ``anchor`` of ``key``, falling back to the nearest enclosing key."""
        key = tuple(key)
        if anchor != FILE:
            while True:
                found = self._lookup(key, anchor)
                if found is not None:
                    return self._to_span(found)
                if not key:
                    break
                if anchor == HEADER:
                    break
                key = key[:-1]
                anchor = TABLE
        return file_start(self.text)

    def _lookup(self, key, anchor):
        if anchor == VALUE:
            order = (self.values, self.keys, self.headers)
        elif anchor == TABLE:
            order = (self.headers, self.keys)
        elif anchor == HEADER:
            order = (self.headers,)
        else:
            order = (self.keys, self.headers)
        for table in order:
            found = table.get(key)
            if found is not None:
                return found
        return None

    def position(self, offset: int):
        """1-based (line, column) of a character offset."""
        if self._line_starts is None:
            line_start = self.text.rfind("\n", 0, offset) + 1
            return self.text.count("\n", 0, line_start) + 1, offset - line_start + 1
        line = bisect_right(self._line_starts, offset)
        return line, offset - self._line_starts[line - 1] + 1

    def _to_span(self, offsets):
        start, end = offsets
        line, column = self.position(start)
        end_line, end_column = self.position(end)
        return line, column, end_line, end_column

    def suppressions(self, line: int):
        """Codes suppressed on ``line`` by ``# smdl: ignore[SM106, SM107]``; ``{"*"}`` for a bare ignore."""
        return suppressed_codes(self.comments.get(line))


def _line_ends(text: str):
    yield 0
    pos = text.find("\n")
    while pos >= 0:
        yield pos + 1
        pos = text.find("\n", pos + 1)


def file_start(text: str):
    """The span of the first line: where findings about the whole file point."""
    end = text.find("\n")
    first_line = text if end < 0 else text[:end]
    return (1, 1, 1, max(2, len(first_line.rstrip("\r")) + 1) if first_line else 1)


class _Scanner:
    """One pass over TOML text, filling a :class:`PositionIndex`."""

    def __init__(self, index: PositionIndex, record_comments: bool):
        self.index = index
        self.text = index.text
        self.record_comments = record_comments
        self.pos = 0
        self.table = ()  # path of the current [table] or [[array]] element
        self.array_counts: dict = {}  # resolved path of an array of tables -> tables seen

    def run(self, start: int, headers, body: bool):
        text, n = self.text, len(self.text)
        self.pos = start
        seen = 0
        while True:
            self.skip_gap()
            if self.pos >= n:
                return
            if text[self.pos] == "[":
                if headers is not None and seen >= headers:
                    return
                seen += 1
                simple = _SIMPLE_HEADER.match(text, self.pos)
                if simple is not None:
                    self.simple_header(simple)
                elif text.startswith("[[", self.pos):
                    self.array_table_header()
                else:
                    self.table_header()
                if not body:
                    return
            else:
                simple = _SIMPLE_PAIR.match(text, self.pos)
                if simple is not None:
                    path = self.table + (simple.group(1),)
                    self.index.keys.setdefault(path, simple.span(1))
                    self.index.values[path] = simple.span(2)
                    self.pos = simple.end(2)
                else:
                    self.key_value(self.table)

    # -- lexical helpers ------------------------------------------------------------

    def skip_gap(self):
        """Skip blank space, newlines and comments (recording the comments on full scans)."""
        text, pos = self.text, self.pos
        while True:
            pos = run_end(_BLANK, text, pos)
            if not text.startswith("#", pos):
                break
            end = text.find("\n", pos)
            end = len(text) if end < 0 else end
            if self.record_comments:
                # No string can lie in a gap, so every `#` here starts a real comment.
                line, _ = self.index.position(pos)
                self.index.comments.setdefault(line, text[pos:end])
            pos = end
        self.pos = pos

    def skip_space(self):
        self.pos = run_end(_SPACE, self.text, self.pos)

    def expect(self, literal: str):
        if not self.text.startswith(literal, self.pos):
            raise ValueError(f"expected {literal!r} at {self.pos}")
        self.pos += len(literal)

    def key(self):
        """A dotted key: list of ``(name, (start, end))``."""
        parts = []
        text = self.text
        while True:
            self.skip_space()
            start = self.pos
            ch = text[start]
            if ch == '"':
                end = basic_string_end(text, start)
                name = tomli.loads("k = " + text[start:end])["k"]
            elif ch == "'":
                match = LITERAL.match(text, start)
                if match is None:
                    raise ValueError(f"unclosed key at {start}")
                end = match.end()
                name = text[start + 1 : end - 1]
            else:
                match = _BARE_KEY.match(text, start)
                if match is None:
                    raise ValueError(f"no key at {start}")
                end = match.end()
                name = match.group()
            self.pos = end
            parts.append((name, (start, end)))
            self.skip_space()
            if text.startswith(".", self.pos):
                self.pos += 1
                continue
            return parts

    def resolve(self, parts):
        """Turn a header's key parts into a document path, recording each part's span.

        A part naming an array of tables enters its latest table, as TOML does.
        """
        path = ()
        for name, span in parts:
            path += (name,)
            self.index.keys.setdefault(path, span)
            count = self.array_counts.get(path)
            if count:
                path += (count - 1,)
        return path

    # -- statements ---------------------------------------------------------------

    def table_header(self):
        start = self.pos
        self.expect("[")
        parts = self.key()
        self.expect("]")
        path = self.resolve(parts)
        self.index.headers.setdefault(path, (start, self.pos))
        self.table = path

    def simple_header(self, match):
        """A header of bare keys without spaces (``[a.b.c]``), read from one regex match."""
        parts = []
        offset = match.start(1)
        for name in match.group(1).split("."):
            parts.append((name, (offset, offset + len(name))))
            offset += len(name) + 1
        path = self.resolve(parts)
        self.index.headers.setdefault(path, match.span())
        self.table = path
        self.pos = match.end()

    def array_table_header(self):
        start = self.pos
        self.expect("[[")
        parts = self.key()
        self.expect("]]")
        path = self.resolve(parts[:-1]) + (parts[-1][0],)
        count = self.array_counts.get(path, 0)
        self.array_counts[path] = count + 1
        span = (start, self.pos)
        self.index.headers.setdefault(path, span)
        self.index.keys.setdefault(path, parts[-1][1])
        self.index.headers[path + (count,)] = span
        self.table = path + (count,)

    def key_value(self, base):
        parts = self.key()
        path = base
        for name, span in parts:
            path = path + (name,)
            self.index.keys.setdefault(path, span)
        self.expect("=")
        self.skip_space()
        self.value(path)

    def value(self, path):
        text = self.text
        start = self.pos
        ch = text[start]
        if ch == "[":
            self.array(path)
        elif ch == "{":
            self.inline_table(path)
        elif ch == '"':
            if text.startswith('"""', start):
                self.pos = multiline_basic_end(text, start)
            else:
                simple = _SIMPLE_BASIC.match(text, start)
                self.pos = simple.end() if simple else basic_string_end(text, start)
        elif ch == "'":
            if text.startswith("'''", start):
                self.pos = multiline_literal_end(text, start)
            else:
                match = LITERAL.match(text, start)
                if match is None:
                    raise ValueError(f"unclosed string at {start}")
                self.pos = match.end()
        else:
            self.pos = scalar_end(text, start)
        self.index.values[path] = (start, self.pos)

    def array(self, path):
        self.expect("[")
        item = 0
        while True:
            self.skip_gap()
            if self.text.startswith("]", self.pos):
                self.pos += 1
                return
            self.value(path + (item,))
            item += 1
            self.skip_gap()
            if self.text.startswith(",", self.pos):
                self.pos += 1

    def inline_table(self, path):
        self.expect("{")
        while True:
            self.skip_gap()
            if self.text.startswith("}", self.pos):
                self.pos += 1
                return
            self.key_value(path)
            self.skip_gap()
            if self.text.startswith(",", self.pos):
                self.pos += 1


def build(text: str) -> PositionIndex:
    """Index the whole of ``text`` (TOML that tomli accepted)."""
    return PositionIndex(text)
