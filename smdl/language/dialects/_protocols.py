"""The :class:`Dialect` and :class:`Locator` protocols (see :mod:`smdl.language.dialects`).

Kept apart so that validating a file does not import :mod:`typing` (a few
milliseconds of start-up); ``smdl.language.dialects.Dialect`` loads this module on first use.
"""

from __future__ import annotations

from typing import Protocol


class Locator(Protocol):
    """Positions of neutral key paths in one text, and its inline suppressions."""

    def span(self, key: tuple, anchor: str) -> tuple[int, int, int, int]:
        """``(line, column, end_line, end_column)``: 1-based, characters, end exclusive;
        the nearest enclosing key when ``key`` is not written, else the file start."""
        ...

    def suppressions(self, line: int) -> frozenset:
        """Codes suppressed on ``line`` by ``# smdl: ignore[SM106]``; ``{"*"}`` for a bare ignore."""
        ...


class Dialect(Protocol):
    """One input language: detect by name, parse, tell a spec, locate, word."""

    name: str  # "toml" | "yaml"
    composes: bool  # whether its specs may nest machines, run concurrences, use `extends` (else SM005)

    def claims(self, path: str) -> bool:
        """Whether files of this name are written in this dialect (by name only)."""
        ...

    def parse(self, text: str) -> tuple:
        """``(document | None, diagnostics)``: the NEUTRAL document (the TOML-shaped dict the
        schema and the model read), or None with SM002 diagnostics at the parser's position.
        Findings about the dialect's own structure may come with a (partial) document."""
        ...

    def is_spec(self, document: dict) -> bool:
        """Whether a parsed document is a spec (has any of the language's top-level keys)."""
        ...

    def locator(self, text: str, document) -> Locator:
        """Positions for neutral key paths; built lazily, only when a finding needs one."""
        ...

    def words(self):
        """How messages name this dialect's structures: a :class:`smdl.language.dialects.Words`."""
        ...
