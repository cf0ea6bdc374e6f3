"""``smdl validate --fix``: apply the fixes findings carry, in rounds, each round validated again.

One file at a time: the findings of its text that carry a fix (safe ones, and unsafe ones
with ``unsafe``) are applied together when their edits do not overlap (an overlapping fix
waits for the next round), and the text is validated again through :class:`Session`, the
one validation service. A round that brings a finding that was not there before is undone
and its fixes are tried one at a time; a fix that brings a new finding on its own is
undone for good. Rounds go on until no fix applies, at most :data:`ROUNDS`.
"""

from __future__ import annotations

from smdl.rules.fixes import apply, overlaps

ROUNDS = 10


class Applied:
    """A fix that was kept: the finding it ended (code, position in the text it was made on) and its message."""

    __slots__ = ("code", "line", "column", "message")

    def __init__(self, code, line, column, message):
        self.code = code
        self.line = line
        self.column = column
        self.message = message

    def __str__(self) -> str:
        return f"Fixed {self.code} at {self.line}:{self.column}: {self.message}"


def fix_text(text: str, findings, unsafe: bool = False, rounds: int = ROUNDS):
    """``(fixed text, [Applied])`` for ``text``; ``findings(text)`` validates a text and
    returns its located findings (the file's own)."""
    applied: list = []
    refused: set = set()  # fixes that brought a new finding: not tried again
    found = findings(text)
    for _ in range(rounds):
        chosen = _choose(found, unsafe, refused)
        if not chosen:
            break
        before = _identities(found)
        candidate = apply(text, [e for d in chosen for e in d.fix.edits])
        after = findings(candidate)
        if not _new(after, before, chosen):
            text, found = candidate, after
            applied.extend(_applied(d) for d in chosen)
            continue
        progress = False
        for diagnostic in chosen:  # one at a time: keep those that bring nothing new
            candidate = apply(text, diagnostic.fix.edits)
            after = findings(candidate)
            if _new(after, _identities(found), (diagnostic,)):
                refused.add(_identity(diagnostic))
                continue
            text, found, progress = candidate, after, True
            applied.append(_applied(diagnostic))
            break  # the others' edits were made on the old text: the next round places them again
        if not progress and not _choose(found, unsafe, refused):
            break
    return text, applied


def _choose(found, unsafe, refused) -> list:
    chosen: list = []
    edits: list = []
    for diagnostic in sorted(found):
        fix = diagnostic.fix
        if not fix or not fix.edits or not (fix.safe or unsafe) or _identity(diagnostic) in refused:
            continue
        if any(overlaps(edit, other) for edit in fix.edits for other in edits):
            continue  # the next round
        chosen.append(diagnostic)
        edits.extend(fix.edits)
    return chosen


def _identity(diagnostic) -> tuple:
    # not the message: fixing one typo may reword another finding (what it cuts off)
    return diagnostic.code, diagnostic.key, diagnostic.anchor


def _identities(found) -> dict:
    counts: dict = {}
    for diagnostic in found:
        counts[_identity(diagnostic)] = counts.get(_identity(diagnostic), 0) + 1
    return counts


def _new(after, before: dict, chosen) -> bool:
    """Whether ``after`` has a finding ``before`` did not have, or still has one the fixes should have ended."""
    left = dict(before)
    for diagnostic in chosen:
        left[_identity(diagnostic)] -= 1
    for diagnostic in after:
        ident = _identity(diagnostic)
        if left.get(ident, 0) <= 0:
            return True
        left[ident] -= 1
    return False


def _applied(diagnostic) -> Applied:
    return Applied(diagnostic.code, diagnostic.line, diagnostic.column, diagnostic.fix.message)


def validator(session_factory, path: str, parent=None):
    """``findings(text)`` for :func:`fix_text`: ``text`` validated as the file ``path`` (a new
    session each time, so the referenced files are read as they are now)."""
    from smdl.validate import Source

    def findings(text: str) -> list:
        checked = session_factory().validate(Source(path, text), parent)
        return list(checked.result.diagnostics) if checked is not None else []

    return findings
