"""Columns in the client's units: smdl counts code points, LSP counts UTF-16 units by default.

A column here is 0-based. ``encoding`` is the LSP ``PositionEncodingKind`` value agreed at
initialisation: ``"utf-16"`` (the default), ``"utf-32"`` (code points, smdl's own unit) or
``"utf-8"`` (bytes). Both ways are needed: findings go out (:func:`to_client`), cursor
positions come in (:func:`from_client`).
"""

from __future__ import annotations

UTF8 = "utf-8"
UTF16 = "utf-16"
UTF32 = "utf-32"


def _units(ch: str, encoding: str) -> int:
    code = ord(ch)
    if encoding == UTF8:
        if code < 0x80:
            return 1
        if code < 0x800:
            return 2
        return 3 if code < 0x10000 else 4
    if encoding == UTF32:
        return 1
    return 2 if code >= 0x10000 else 1


def to_client(line_text: str, column: int, encoding: str = UTF16) -> int:
    """The client column of the code-point ``column`` (0-based) in ``line_text``."""
    if encoding == UTF32 or line_text.isascii():
        return column
    return sum(_units(ch, encoding) for ch in line_text[:column]) + max(0, column - len(line_text))


def from_client(line_text: str, column: int, encoding: str = UTF16) -> int:
    """The code-point column of the client ``column`` in ``line_text`` (a unit inside a
    character counts as that character; past the end is the end)."""
    if encoding == UTF32 or line_text.isascii():
        return min(column, len(line_text))
    units = 0
    for index, ch in enumerate(line_text):
        if units >= column:
            return index
        units += _units(ch, encoding)
        if units > column:
            return index
    return len(line_text)


def lines_of(text: str) -> list:
    """The lines of ``text`` as LSP counts them (``\\n``, ``\\r\\n`` and ``\\r`` end a line)."""
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
