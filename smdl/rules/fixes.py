"""The fix a finding may carry: what to change in the text to end it (``smdl validate --fix``,
the language server's quick fixes; one implementation for both).

A check knows names, not positions, so it attaches a :class:`Fix` whose ``wants`` say what
to change in terms of key paths: :class:`Rename` (the token that spells ``old`` becomes
``new``) or :class:`Insert` (a new first line in a table). When the finding is located
(:func:`smdl.language.result.locate`), :mod:`smdl.language.fixes` turns the wants into
:class:`Edit` records (offsets and line:column spans of the finding's own file, in code
points) or drops the fix when the text is not spelt as expected. An edit replaces exactly
its span; every other character of the file stays.

Keys in wants are relative to the finding's key (``up`` parts dropped from its end, then
``tail`` appended), so a finding moved under a prefix (a nested machine's body) keeps a
fix that still points at the right place.
"""

from __future__ import annotations

from collections import namedtuple

SAFE = "safe"
UNSAFE = "unsafe"


class Rename(namedtuple("Rename", "old new up tail anchor", defaults=(0, (), None))):
    """The token at the finding's key (``up``/``tail``: another key near it; ``anchor``:
    None for the finding's own) that spells ``old`` becomes ``new``, quoted as it was."""

    __slots__ = ()


class Insert(namedtuple("Insert", "line up tail", defaults=(0, ()))):
    """``line`` (``key = value`` written in the file's dialect by the resolver) becomes the
    first line of the table at the finding's key (``up``/``tail`` as for :class:`Rename`)."""

    __slots__ = ()


class Edit(namedtuple("Edit", "start end new line column end_line end_column")):
    """Replace ``text[start:end]`` by ``new``; ``line``/``column`` 1-based code points, end exclusive."""

    __slots__ = ()


class Fix(namedtuple("Fix", "message safety wants edits", defaults=((),))):
    """``message`` says what changes (`GO_HOME -> GO_TO_HOME`); ``safety`` is :data:`SAFE`
    or :data:`UNSAFE`; ``edits`` are filled in when the finding is located."""

    __slots__ = ()

    @property
    def safe(self) -> bool:
        return self.safety == SAFE

    @property
    def resolved(self) -> bool:
        return bool(self.edits)


def rename(old, new, safe=True, up=0, tail=(), anchor=None, more=()) -> Fix:
    """The fix that renames ``old`` to ``new`` at the finding's own token (and ``more`` renames)."""
    wants = (Rename(old, new, up, tuple(tail), anchor), *more)
    return Fix(f"{old} -> {new}", SAFE if safe else UNSAFE, wants)


def relative(key, up: int, tail) -> tuple:
    """The key path ``up`` parts above ``key`` and then down ``tail``."""
    key = tuple(key)
    return key[: len(key) - up] + tuple(tail) if up else key + tuple(tail)


def overlaps(first: Edit, second: Edit) -> bool:
    """Whether two edits touch the same characters (an insertion touches its point)."""
    return first.start < second.end and second.start < first.end or first.start == second.start


def apply(text: str, edits) -> str:
    """``text`` with ``edits`` (which do not overlap) applied."""
    out, at = [], 0
    for edit in sorted(edits, key=lambda e: (e.start, e.end)):
        out.append(text[at : edit.start])
        out.append(edit.new)
        at = edit.end
    out.append(text[at:])
    return "".join(out)
