"""Names and values as SCXML writes them: XML ids, events, ECMAScript literals, attributes.

Names become XML ids injectively: letters, digits, ``-`` and ``_`` stay, anything else
(and a ``_`` that starts ``_x``, and a leading digit or ``-``) is written ``_xHHHH_``
(the XML name escaping of .NET, reversible), so a dot, a space or markup in a name can
neither break the document nor make two names, or an event and its prefix, collide.
Values are ECMAScript literals (JSON, plus ``Infinity`` and ``NaN``); TOML dates and times,
which have no ECMAScript literal, become ISO 8601 strings. The bottom of the exporter:
:mod:`smdl.generate.export.scxml_tree` and :mod:`smdl.generate.export.scxml_data` write
with these, :mod:`smdl.generate.export.scxml` puts the document together.
"""

from __future__ import annotations

import datetime
import json
import math
import re

SCXML_NS = "http://www.w3.org/2005/07/scxml"
SMDL_NS = "urn:smdl:scxml"
PREEMPT_EVENT = "smdl.preempt"
PREEMPTED = "smdl.PREEMPTED"

_KEEP = re.compile(r"[A-Za-z0-9_-]")


def xml_id(name: str) -> str:
    """A valid, collision-free XML id (NCName without dots) for any name."""
    out = []
    for index, ch in enumerate(name):
        starts_escape = ch == "_" and name[index + 1 : index + 2] == "x"
        leading = index == 0 and not (ch.isascii() and (ch.isalpha() or ch == "_"))
        if _KEEP.fullmatch(ch) and not starts_escape and not leading:
            out.append(ch)
        else:
            out.append("".join(f"_x{unit:04X}_" for unit in _utf16(ch)))
    return "".join(out) or "_x_"


def _utf16(ch: str):
    data = ch.encode("utf-16-be")
    return [int.from_bytes(data[i : i + 2], "big") for i in range(0, len(data), 2)]


def event(outcome: str) -> str:
    """The event a state raises when it returns ``outcome``."""
    return "outcome." + xml_id(outcome)


def ecmascript(value) -> str:
    """An ECMAScript expression for a spec value."""
    if isinstance(value, float) and (math.isinf(value) or math.isnan(value)):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, list):
        return "[" + ", ".join(ecmascript(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))}: {ecmascript(v)}" for k, v in value.items()) + "}"
    if isinstance(value, (datetime.date, datetime.time)):
        return json.dumps(value.isoformat())
    return json.dumps(value, ensure_ascii=False)


def attr(value: str) -> str:
    """A quoted XML attribute value (markup, quotes and whitespace escaped)."""
    escaped = value.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")
    escaped = escaped.replace("\t", "&#9;").replace("\n", "&#10;").replace("\r", "&#13;")
    return '"' + "".join(ch if _xml_char(ch) else f"\\u{ord(ch):04X}" for ch in escaped) + '"'


def _xml_char(ch: str) -> bool:
    code = ord(ch)
    return code in (0x9, 0xA, 0xD) or 0x20 <= code <= 0xD7FF or 0xE000 <= code <= 0xFFFD or code >= 0x10000


def comment(text: str) -> str:
    """Text safe inside an XML comment (no ``--``, no control characters)."""
    cleaned = "".join(ch if _xml_char(ch) and ch not in "\r\n" else "?" for ch in text)
    return cleaned.replace("--", "- -").rstrip("-")


class ExportError(ValueError):
    """A machine this exporter cannot write (said to the user in one line)."""
