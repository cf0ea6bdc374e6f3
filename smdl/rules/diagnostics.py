"""The one diagnostic record every stage of smdl produces and every formatter reads.

Checks do not compute positions: they name the key path at fault and which part of
it (``anchor``); the report stage fills in line and column from the position index,
so a clean file never pays for positions.
"""

from __future__ import annotations

from collections import namedtuple

ERROR = "error"
WARNING = "warning"
SEVERITIES = (ERROR, WARNING)

# Which part of a key path a diagnostic points at.
KEY = "key"  # the key itself (`initial_sate = true` -> `initial_sate`)
VALUE = "value"  # the value after `=`, or an array entry
TABLE = "table"  # the table's header (`[state_descriptions.A]`), else its key
HEADER = "header"  # the table's own `[header]` only, else the start of the file
FILE = "file"  # the start of the file

_Diagnostic = namedtuple(
    "_Diagnostic",
    "line column end_line end_column code severity message key anchor subject related silenced fix",
    defaults=((), (), (), ()),
)

# What a finding is about, for consumers that must not decode key paths or codes
# (diagrams, editors): ``subject`` is a tuple of strings whose first item is the kind.
STATE = "state"  # ("state", NAME): a state description (unreachable, trap, not listed...)
TRANSITION = "transition"  # ("transition", STATE, OUTCOME, TARGET)
OUTCOME = "outcome"  # ("outcome", NAME): a machine outcome
INITIALS = "initial"  # ("initial", NAME, ...): the states marked initial (SM103), or ("initial",) for none (SM102)


class Diagnostic(_Diagnostic):
    """A finding: immutable, sortable by position (line, column, code).

    ``line``/``column`` are 1-based, counted in characters (code points);
    ``end_column`` is exclusive. They are 0 until the diagnostic is located.
    ``key`` is the key path at fault as a tuple of keys and array indices.
    ``subject`` says what the finding is about (see ``STATE`` ... ``INITIALS``), ``()``
    when nothing more than the key path can be said. ``related`` holds other places
    that explain it, as ``(path, line, column, message)`` tuples (for example the
    class a spec names; SARIF ``relatedLocations``, a second text line). ``silenced``
    names the codes this finding kept quiet in this file (an SM101 that cuts states off
    stands for their SM106/SM107), so a selection of those codes still shows it.
    ``fix`` is the :class:`smdl.rules.fixes.Fix` that ends it, ``()`` when there is none.
    """

    __slots__ = ()

    @classmethod
    def make(cls, code, severity, message, key=(), anchor=KEY, position=None, subject=(), related=(), silenced=(), fix=()):
        line, column, end_line, end_column = position or (0, 0, 0, 0)
        return cls(
            line,
            column,
            end_line,
            end_column,
            code,
            severity,
            message,
            tuple(key),
            anchor,
            tuple(subject),
            tuple(related),
            tuple(silenced),
            fix or (),
        )

    @property
    def located(self) -> bool:
        return self.line > 0

    def at(self, position) -> Diagnostic:
        """Return a copy placed at ``(line, column, end_line, end_column)``."""
        line, column, end_line, end_column = position
        return self._replace(line=line, column=column, end_line=end_line, end_column=end_column)

    @property
    def dotted_key(self) -> str:
        return format_key(self.key)


_BARE = frozenset("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


def format_key(key) -> str:
    """Write a key path the way TOML would: ``state_descriptions."A B".transitions``, ``states[2]``."""
    out = ""
    for part in key:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        text = part if part and _BARE.issuperset(part) else quote(part)
        out += f".{text}" if out else text
    return out


def quote(text: str) -> str:
    """Quote ``text`` as a TOML basic string (also how names appear in messages when odd)."""
    escaped = []
    for ch in text:
        if ch == '"' or ch == "\\":
            escaped.append("\\" + ch)
        elif ch == "\n":
            escaped.append("\\n")
        elif ch == "\t":
            escaped.append("\\t")
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            escaped.append(f"\\u{ord(ch):04X}")
        else:
            escaped.append(ch)
    return '"' + "".join(escaped) + '"'


_NAME_LIMIT = 80
_SHOWN = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}


def printable(text: str) -> str:
    """``text`` safe to print on a terminal or in a CI log: control characters escaped.

    The reports pass every message and path through this: a message may echo user text
    (a reference, a file name, a value read from another file), and a raw escape sequence
    there could recolour, hide or rewrite the log. C0 and C1 controls and DEL become
    ``\\uXXXX`` (newline, CR and tab ``\\n``, ``\\r``, ``\\t``), as do the bidirectional
    overrides and isolates that can reorder what is shown. Everything else is kept.
    """
    if text.isprintable():
        return text
    return "".join(_SHOWN.get(ch) or (f"\\u{ord(ch):04X}" if _unsafe(ch) else ch) for ch in text)


def _unsafe(ch: str) -> bool:
    code = ord(ch)
    return code < 0x20 or 0x7F <= code <= 0x9F or 0x202A <= code <= 0x202E or 0x2066 <= code <= 0x2069


def name(text) -> str:
    """Show a name in a message: in backticks, control characters escaped, long names cut."""
    if not isinstance(text, str):
        text = repr(text)
    shown = text if _printable(text) else quote(text)[1:-1]
    if len(shown) > _NAME_LIMIT:
        shown = shown[: _NAME_LIMIT - 1] + "…"
    return f"`{shown}`"


def _printable(text: str) -> bool:
    return text.isprintable() and "`" not in text
