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

from smdl.diagnostics import format_key as _toml_key

TYPE_CHECKING = False  # not typing's: importing typing costs start-up time
if TYPE_CHECKING:
    from smdl.dialects._protocols import Dialect, Locator

__all__ = ["DIALECTS", "TOML_WORDS", "Dialect", "Locator", "Words", "choose", "default", "for_path"]


class Words:
    """How messages name a dialect's structures (a plain class: no :mod:`typing` at start-up)."""

    __slots__ = ("language", "table", "array", "key", "format_key")

    def __init__(self, language: str, table: str, array: str, key: str, format_key):
        self.language = language  # "TOML": in "TOML syntax error"
        self.table = table  # a key-value mapping: "table" (TOML), "mapping" (YAML)
        self.array = array  # a sequence: "array" (TOML), "list" (YAML)
        self.key = key  # "key"
        self.format_key = format_key  # key path -> how the dialect writes it: `state_descriptions.A`

    @property
    def syntax_error(self) -> str:
        return f"{self.language} syntax error"

    def a(self, word: str) -> str:
        """``word`` with its indefinite article: ``a table``, ``an array``."""
        return f"an {word}" if word[:1] in "aeiou" else f"a {word}"

    def __repr__(self) -> str:
        return f"Words({self.language!r}, {self.table!r}, {self.array!r}, {self.key!r})"


TOML_WORDS = Words("TOML", "table", "array", "key", _toml_key)


def __getattr__(name: str):
    if name in ("Dialect", "Locator"):
        from smdl.dialects import _protocols

        return getattr(_protocols, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
