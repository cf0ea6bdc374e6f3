"""Input languages ("dialects") behind one small interface, chosen by file name.

The pipeline reads bytes, decodes them (:mod:`smdl.read`), then hands the text to a
:class:`Dialect`: it parses the text into the NEUTRAL document (the TOML-shaped dict
the schema and the model read), says whether a document is a spec, locates key paths
for the findings that need a position, and says how messages name its structures.
Nothing after parsing knows which dialect wrote the spec. A second input language is
one more module here, registered in :data:`DIALECTS`.
"""

from __future__ import annotations

import os
from typing import NamedTuple, Protocol

from smdl.diagnostics import format_key as _toml_key


class Words(NamedTuple):
    """How messages name a dialect's structures."""

    language: str  # "TOML": in "TOML syntax error"
    table: str  # a key-value mapping: "table" (TOML), "mapping" (YAML)
    array: str  # a sequence: "array" (TOML), "list" (YAML)
    key: str  # "key"
    format_key: object  # key path -> how the dialect writes it (``state_descriptions.A``)

    @property
    def syntax_error(self) -> str:
        return f"{self.language} syntax error"

    def a(self, word: str) -> str:
        """``word`` with its indefinite article: ``a table``, ``an array``."""
        return f"an {word}" if word[:1] in "aeiou" else f"a {word}"


TOML_WORDS = Words("TOML", "table", "array", "key", _toml_key)


class Locator(Protocol):
    """Positions of neutral key paths in one text, and its inline suppressions."""

    def span(self, key: tuple, anchor: str) -> tuple[int, int, int, int]:
        """``(line, column, end_line, end_column)``: 1-based, characters, end exclusive;
        the nearest enclosing key when ``key`` is not written, else the file start."""
        ...

    def suppressions(self, line: int) -> frozenset:
        """Codes suppressed on ``line`` (``{"*"}`` for a bare ignore)."""
        ...


class Dialect(Protocol):
    """One input language: parse, detect, locate, word."""

    name: str

    def claims(self, path: str) -> bool:
        """Whether files of this name are written in this dialect (by name only)."""
        ...

    def parse(self, text: str) -> tuple:
        """``(document | None, diagnostics)``: the neutral document, or None with SM002."""
        ...

    def is_spec(self, document: dict) -> bool:
        """Whether a parsed document is a spec (has any of the language's top-level keys)."""
        ...

    def locator(self, text: str, document) -> Locator:
        """Positions for neutral key paths; built lazily, only when a finding needs one."""
        ...

    def words(self) -> Words: ...


def _registry() -> list:
    from smdl.dialects.toml import TOML
    from smdl.dialects.yaml import DIALECT as YAML

    return [TOML, YAML]


DIALECTS: list = _registry()


def for_path(path: str):
    """The dialect that claims ``path`` by its file name, or None."""
    base = os.path.basename(path)
    for dialect in DIALECTS:
        if dialect.claims(base):
            return dialect
    return None


def default():
    """The dialect of text whose name claims none (stdin, ``<string>``): TOML."""
    from smdl.dialects.toml import TOML

    return TOML


def choose(path: str, dialect=None):
    """``dialect`` if given, else the one ``path`` names, else the default."""
    return dialect or for_path(path) or default()
