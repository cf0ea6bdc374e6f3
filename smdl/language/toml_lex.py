"""Lexing TOML strings and scalars: where each ends, in linear time and bounded memory.

A string's end is found by searching for a quote preceded by an even number of
backslashes, never with a regex alternation under a repeat: those made the regex engine
keep a backtracking entry per character (gigabytes for a 50 MB string). Every helper
raises ValueError (or IndexError at the end of the text) on text it cannot follow.
"""

from __future__ import annotations

import re

_BACKSLASHES_QUOTE = re.compile(r'\\*"')
_QUOTES = re.compile(r'"+')
_APOSTROPHES = re.compile(r"'+")
LITERAL = re.compile(r"'[^'\n]*'")
SCALAR = re.compile(r"[A-Za-z0-9_+\-.:]+")
_DATETIME = re.compile(
    r"\d{4}-\d{2}-\d{2}(?:[Tt ]\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?(?:[Zz]|[+-]\d{2}:\d{2})?)?"
    r"|\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?"
)


def run_end(pattern, text: str, pos: int) -> int:
    """End of the (possibly empty) run ``pattern`` matches at ``pos``."""
    match = pattern.match(text, pos)
    return match.end() if match else pos


def _unescaped_quote(text: str, pos: int, start: int) -> int:
    """Offset of the first `"` at or after ``pos`` that no backslash escapes."""
    while True:
        match = _BACKSLASHES_QUOTE.search(text, pos)
        if match is None:
            raise ValueError(f"unclosed string at {start}")
        if (match.end() - 1 - match.start()) % 2 == 0:
            return match.end() - 1
        pos = match.end()


def basic_string_end(text: str, start: int) -> int:
    """End offset of the one-line basic string opening at ``start`` (ValueError if unclosed)."""
    end = _unescaped_quote(text, start + 1, start) + 1
    if text.find("\n", start, end) >= 0:
        raise ValueError(f"unclosed string at {start}")
    return end


def multiline_basic_end(text: str, start: int) -> int:
    """End offset of a multi-line basic string opening at ``start``, closing quotes included."""
    pos = start + 3
    while True:
        quote = _unescaped_quote(text, pos, start)
        length = run_end(_QUOTES, text, quote) - quote
        if length >= 3:  # the closing quotes; up to two more belong to the content
            return quote + min(length, 5)
        pos = quote + length


def multiline_literal_end(text: str, start: int) -> int:
    """End offset of a multi-line literal string opening at ``start``, closing quotes included."""
    close = text.find("'''", start + 3)
    if close < 0:
        raise ValueError(f"unclosed string at {start}")
    return close + min(run_end(_APOSTROPHES, text, close) - close, 5)


def scalar_end(text: str, start: int) -> int:
    """End of a number, boolean or date-time value."""
    match = _DATETIME.match(text, start) if text[start].isdigit() else None
    if match is not None:
        end = match.end()
        # The date-time regex may stop early for a number like 1979-05-27 that is
        # followed by more scalar characters; extend over them.
        more = SCALAR.match(text, end)
        if more and not text[end].isspace():
            end = more.end()
        return end
    match = SCALAR.match(text, start)
    if match is None:
        raise ValueError(f"no value at {start}")
    return match.end()
