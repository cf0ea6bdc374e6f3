"""The TOML dialect: tomli parses (the single source of truth for values), and the
position index of :mod:`smdl.language.index` locates key paths when a finding needs it."""

from __future__ import annotations

import re

from smdl.language.detect import SPEC_KEYS
from smdl.language.dialects.base import TOML_WORDS, Words, claims_toml
from smdl.rules.diagnostics import FILE, VALUE
from smdl.rules.gates import SYNTAX

_POSITION_SUFFIX = re.compile(r"\s*\(at (?:line \d+, column \d+|end of document)\)$")


class TomlDialect:
    name = "toml"
    composes = True  # nested machines, concurrences, `extends`: read by smdl.compose

    def claims(self, path: str) -> bool:
        return claims_toml(path)

    def parse(self, text: str):
        """``(document | None, diagnostics)``; syntax errors are SM002 at tomli's position."""
        import tomli

        try:
            return tomli.loads(text), []
        except tomli.TOMLDecodeError as exc:
            line, column = _error_position(exc, text)
            message = _POSITION_SUFFIX.sub("", getattr(exc, "msg", None) or str(exc))
            position = (line, column, line, column + 1)
            return None, [SYNTAX(f"{TOML_WORDS.syntax_error}: {_sentence(message)}", anchor=VALUE, position=position)]
        except RecursionError:
            message = f"{TOML_WORDS.syntax_error}: arrays or inline tables are nested too deeply to read"
            return None, [SYNTAX(message, anchor=FILE, position=(1, 1, 1, 1))]

    def is_spec(self, document) -> bool:
        return isinstance(document, dict) and any(key in document for key in SPEC_KEYS)

    def locator(self, text: str, document):
        from smdl.language.dialects.toml_locator import TomlLocator

        return TomlLocator(text, document)

    def words(self) -> Words:
        return TOML_WORDS

    def __repr__(self) -> str:
        return "TomlDialect()"


TOML = TomlDialect()


def _error_position(exc, text: str):
    line = getattr(exc, "lineno", None)
    column = getattr(exc, "colno", None)
    if not line or not column:
        return 1, 1
    # tomli reports "end of document" one past the last character; keep it inside the file.
    lines = text.split("\n")
    line = min(line, len(lines))
    column = min(column, len(lines[line - 1]) + 1)
    return line, column


def _sentence(message: str) -> str:
    message = message.rstrip(".")
    return message[:1].lower() + message[1:] if message[:1].isupper() and message[1:2].islower() else message
