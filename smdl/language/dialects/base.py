"""What the dialects share without importing one another: how messages name their
structures (:class:`Words`) and which file names each claims (checked before the
dialect itself is imported)."""

from __future__ import annotations

import os

from smdl.rules.diagnostics import format_key as _toml_key


def claims_toml(path: str) -> bool:
    """``*.toml`` and the ``*.toml.<site>`` variants of a spec."""
    return path.endswith(".toml") or ".toml." in path


def claims_yaml(path: str) -> bool:
    """``*.yaml`` / ``*.yml``, in any case."""
    return os.path.basename(str(path)).lower().endswith((".yaml", ".yml"))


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
