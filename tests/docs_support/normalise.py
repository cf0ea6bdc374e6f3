"""Comparing what a doc says a command prints with what it printed.

Exact, except for these normalisations (documented in docs/doc-tests.md), applied to both sides:
- trailing spaces of each line, and blank lines at the start and end, are dropped;
- the sandbox folder the block ran in is written `<project>`;
- a duration such as `1.405s` is written `<duration>s` (timings vary from run to run);
- a run id (32 hexadecimal digits) is written `<run_id>`, an event `"stamp": 1734.5` `"stamp": <stamp>`;
- a line of the expected text that is just `...` matches any number of lines, none included.
"""

from __future__ import annotations

import re

_DURATION = re.compile(r"(?<![\w.])\d+\.\d+s\b")
_RUN_ID = re.compile(r"\b[0-9a-f]{32}\b")
_STAMP = re.compile(r'("stamp":\s*)[0-9.eE+-]+')
ELLIPSIS = "..."


def normalise(text: str, sandbox: str | None = None) -> list[str]:
    if sandbox:
        text = text.replace(sandbox, "<project>")
    text = _DURATION.sub("<duration>s", text)
    text = _RUN_ID.sub("<run_id>", text)
    text = _STAMP.sub(r"\1<stamp>", text)
    lines = [line.rstrip() for line in text.splitlines()]
    while lines and not lines[0]:
        lines.pop(0)
    while lines and not lines[-1]:
        lines.pop()
    return lines


def matches(expected: list[str], actual: list[str]) -> bool:
    """Whether `actual` equals `expected`, a line `...` of `expected` standing for any lines."""
    if not expected:
        return not actual
    head, rest = expected[0], expected[1:]
    if head == ELLIPSIS:
        return any(matches(rest, actual[i:]) for i in range(len(actual) + 1))
    return bool(actual) and actual[0] == head and matches(rest, actual[1:])


def difference(expected: list[str], actual: list[str]) -> str:
    """A readable account of a mismatch, for the failure message."""
    shown = "\n".join(f"    {line}" for line in expected) or "    (nothing)"
    printed = "\n".join(f"    {line}" for line in actual) or "    (nothing)"
    return f"the doc shows:\n{shown}\nbut the command printed (normalised):\n{printed}"
