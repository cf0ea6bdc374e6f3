"""Stage 3: the position index, key path -> where it is written in the text.

tomli gives values but no positions, so this module scans the same text once more
and records, for every key path, the span of its key, of its value and of its table
header. It is built only when there is something to report, and only for text tomli
has already accepted, so it never has to diagnose bad TOML itself.

Key paths are tuples of keys and array indices, as in the parsed document:
``("state_descriptions", "A", "transitions", "done")``, ``("states", 2)``,
``("list", 0, "x")`` for the first ``[[list]]`` table.
Spans are ``(line, column, end_line, end_column)``: 1-based, in characters, end exclusive.
"""

from __future__ import annotations

import re
from bisect import bisect_right

import tomli

from smdl.diagnostics import FILE, HEADER, KEY, TABLE, VALUE

_SPACE = re.compile(r"[ \t]*")
# Blank space, newlines and comments between statements or array entries.
_GAP = re.compile(r"(?:[ \t\r\n]+|#[^\n]*)*")
_COMMENT = re.compile(r"#[^\n]*")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")
_BASIC = re.compile(r'"(?:[^"\\\n]|\\.)*"')
_LITERAL = re.compile(r"'[^'\n]*'")
_ML_BASIC = re.compile(r'"""(?:[^"\\]|\\[\s\S]|""?(?!"))*"""(?:""?)?')
_ML_LITERAL = re.compile(r"'''(?:[^']|''?(?!'))*'''(?:''?)?")
_DATETIME = re.compile(
    r"\d{4}-\d{2}-\d{2}(?:[Tt ]\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?(?:[Zz]|[+-]\d{2}:\d{2})?)?"
    r"|\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?"
)
_SCALAR = re.compile(r"[A-Za-z0-9_+\-.:]+")


class PositionIndex:
    """Spans of keys, values and table headers of one TOML text."""

    def __init__(self, text: str):
        self.text = text
        self._line_starts = [0] + [m.end() for m in re.finditer("\n", text)]
        self.keys: dict = {}
        self.values: dict = {}
        self.headers: dict = {}
        self.comments: dict = {}  # line -> comment text (from the `#`)
        try:
            _Scanner(self).run()
        except (IndexError, ValueError, RecursionError):
            # Text tomli accepted but this scanner did not follow: keep what was found;
            # lookups fall back to enclosing keys, then to the start of the file.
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
        return self._file_start()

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

    def _file_start(self):
        end = self.text.find("\n")
        first_line = self.text if end < 0 else self.text[:end]
        return (1, 1, 1, max(2, len(first_line.rstrip("\r")) + 1) if first_line else 1)

    def position(self, offset: int):
        """1-based (line, column) of a character offset."""
        line = bisect_right(self._line_starts, offset)
        return line, offset - self._line_starts[line - 1] + 1

    def _to_span(self, offsets):
        start, end = offsets
        line, column = self.position(start)
        end_line, end_column = self.position(end)
        return line, column, end_line, end_column

    def suppressions(self, line: int):
        """Codes suppressed on ``line`` by ``# smdl: ignore[SM106, SM107]``; ``{"*"}`` for a bare ignore."""
        comment = self.comments.get(line)
        if not comment:
            return frozenset()
        match = re.search(r"smdl:\s*ignore(?:\[([^\]]*)\])?", comment)
        if not match:
            return frozenset()
        if match.group(1) is None:
            return frozenset({"*"})
        return frozenset(code.strip().upper() for code in match.group(1).split(",") if code.strip())


class _Scanner:
    """One pass over valid TOML, filling a :class:`PositionIndex`."""

    def __init__(self, index: PositionIndex):
        self.index = index
        self.text = index.text
        self.pos = 0
        self.table = ()  # path of the current [table] or [[array]] element
        self.array_counts: dict = {}  # resolved path of an array of tables -> tables seen

    def run(self):
        text, n = self.text, len(self.text)
        while True:
            self.skip_gap()
            if self.pos >= n:
                return
            if text.startswith("[[", self.pos):
                self.array_table_header()
            elif text[self.pos] == "[":
                self.table_header()
            else:
                self.key_value(self.table)

    # -- lexical helpers ------------------------------------------------------------

    def skip_gap(self):
        """Skip blank space, newlines and comments, recording the comments."""
        start = self.pos
        self.pos = _GAP.match(self.text, start).end()
        if "#" in self.text[start : self.pos]:
            # No string can lie in a gap, so every `#` here starts a real comment.
            for match in _COMMENT.finditer(self.text, start, self.pos):
                line, _ = self.index.position(match.start())
                self.index.comments.setdefault(line, match.group())

    def skip_space(self):
        self.pos = _SPACE.match(self.text, self.pos).end()

    def expect(self, literal: str):
        if not self.text.startswith(literal, self.pos):
            raise ValueError(f"expected {literal!r} at {self.pos}")
        self.pos += len(literal)

    def key(self):
        """A dotted key: list of ``(name, (start, end))``."""
        parts = []
        while True:
            self.skip_space()
            start = self.pos
            ch = self.text[start]
            if ch == '"':
                match = _BASIC.match(self.text, start)
                name = tomli.loads("k = " + match.group())["k"]
            elif ch == "'":
                match = _LITERAL.match(self.text, start)
                name = match.group()[1:-1]
            else:
                match = _BARE_KEY.match(self.text, start)
                name = match.group()
            if match is None:
                raise ValueError(f"no key at {start}")
            self.pos = match.end()
            parts.append((name, (start, self.pos)))
            self.skip_space()
            if self.text.startswith(".", self.pos):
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
        path = self._record_key_parts(base, parts)
        self.expect("=")
        self.skip_space()
        self.value(path)

    def _record_key_parts(self, base, parts):
        path = base
        for name, span in parts:
            path = path + (name,)
            self.index.keys.setdefault(path, span)
        return path

    def value(self, path):
        text = self.text
        start = self.pos
        ch = text[start]
        if ch == "[":
            self.array(path)
        elif ch == "{":
            self.inline_table(path)
        else:
            if text.startswith('"""', start):
                pattern = _ML_BASIC
            elif text.startswith("'''", start):
                pattern = _ML_LITERAL
            elif ch == '"':
                pattern = _BASIC
            elif ch == "'":
                pattern = _LITERAL
            elif ch.isdigit() and _DATETIME.match(text, start):
                pattern = _DATETIME
            else:
                pattern = _SCALAR
            match = pattern.match(text, start)
            if match is None or match.end() == start:
                raise ValueError(f"no value at {start}")
            self.pos = match.end()
            # A date-time regex may stop early for a number like 1979-05-27 that is
            # followed by more scalar characters; extend over them.
            if pattern is _DATETIME:
                more = _SCALAR.match(text, self.pos)
                if more and not text[self.pos].isspace():
                    self.pos = more.end()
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
    """Index ``text`` (TOML that tomli accepted)."""
    return PositionIndex(text)
