"""Which files are specs: the one rule directory searches and ``--specs-only`` share.

A document is a spec when it has any of the language's top-level keys, so a spec
that lost some of them (a truncated file, a bad merge) is still checked and fails,
and only files with none of them (``pyproject.toml``, ``rustfmt.toml``) are skipped.
Each dialect applies the rule to its parsed documents (``dialect.is_spec``); broken text
is judged here, for every dialect (`key =` in TOML, `key:` in YAML).
"""

from __future__ import annotations

import re

# The language's top-level keys (`extends` and `machines`: composed specs and libraries).
SPEC_KEYS = ("sm_id", "states", "outcomes", "state_descriptions", "extends", "machines")

# A top-level key at the start of a line: `states = [`, `"sm_id" =`, `[state_descriptions.A]`, `states:`.
_KEY_AT_LINE_START = re.compile(
    r"""^[ \t]*(?:\[\[?[ \t]*)?["']?(?:""" + "|".join(SPEC_KEYS) + r""")["']?[ \t]*[=.\]:]""",
    re.MULTILINE,
)


def mentions_spec_key(text: str) -> bool:
    """For text the parser rejected: whether a line starts with a top-level key of the language.

    A broken spec must fail (SM002), not be skipped as some other TOML file.
    """
    return _KEY_AT_LINE_START.search(text) is not None
