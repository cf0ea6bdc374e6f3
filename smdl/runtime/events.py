"""Monitoring events as strict JSON lines, whatever the states left in userdata.

The fast path is one ``json.dumps``. When it fails (a value that refers to itself, an
int too long to print, NaN or infinity, an object whose ``__repr__`` raises, nesting
deeper than JSON can hold) the event is first turned into plain JSON values with the
rules below, so an events file is always valid JSON and the final ``finished`` event
is always written:

- non-finite floats become the strings ``"NaN"``, ``"Infinity"``, ``"-Infinity"``;
- tuples, sets and frozensets become lists; other objects their ``repr``;
- a container met again inside itself becomes ``"<circular reference>"``, one nested
  deeper than ``MAX_DEPTH`` becomes ``"<nested too deeply>"``, an int too long to print
  ``"<int of N bits>"``, an object whose repr raises a description of it.

Standard library only: generated executors embed this module.
"""

import json
import math
from collections.abc import Callable
from typing import Any

from smdl.runtime.text import safe_repr

Event = dict[str, Any]
OnEvent = Callable[[Event], Any] | None
MAX_DEPTH = 100


def _fallback(value: Any) -> Any:
    if isinstance(value, (set, frozenset, tuple)):
        return list(value)
    return repr(value)


def event_json(event: Event) -> str:
    """One event as one line of strict JSON; never raises for what the event holds."""
    return encode_event(event)[0]


def encode_event(event: Event) -> tuple[str, bool]:
    """The event's JSON line, and whether values had to be rewritten by the rules above."""
    try:
        return json.dumps(event, default=_fallback, ensure_ascii=False, allow_nan=False), False
    except Exception:  # noqa: BLE001 -- anything a value can do wrong: write it the slow, safe way
        return json.dumps(plain_json(event), ensure_ascii=False, allow_nan=False), True


def plain_json(value: Any, depth: int = 0, seen: frozenset[int] = frozenset()) -> Any:
    """``value`` as JSON-able values only, by the rules of this module's docstring."""
    if value is None or isinstance(value, bool):
        return value
    if isinstance(value, str):
        return str.__str__(value)
    if isinstance(value, int):
        return _int(value)
    if isinstance(value, float):
        return _float(value)
    if depth >= MAX_DEPTH:
        return "<nested too deeply>"
    if isinstance(value, (dict, list, tuple, set, frozenset)):
        if id(value) in seen:
            return "<circular reference>"
        inner = seen | {id(value)}
        if isinstance(value, dict):
            return {_key(key): plain_json(item, depth + 1, inner) for key, item in list(value.items())}
        return [plain_json(item, depth + 1, inner) for item in list(value)]
    return safe_repr(value)


def _int(value: int) -> Any:
    try:
        json.dumps(value)
    except ValueError:  # more digits than int-to-text conversion allows
        return f"<int of {value.bit_length()} bits>"
    return int(value)


def _float(value: float) -> Any:
    if math.isnan(value):
        return "NaN"
    if math.isinf(value):
        return "Infinity" if value > 0 else "-Infinity"
    return float(value)


def _key(key: Any) -> str:
    """A dict key as JSON writes it (``true``, ``1``, ``null``); other keys as their repr."""
    if isinstance(key, str):
        return str.__str__(key)
    if key is None or isinstance(key, (bool, int, float)):
        plain = plain_json(key)
        return plain if isinstance(plain, str) else json.dumps(plain)
    return safe_repr(key)


class EventWriter:
    """Writes each event as one JSON line and flushes it, so a crash loses none.

    ``rewritten`` counts the events whose values had to be rewritten to be strict JSON.
    """

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.rewritten = 0

    def __call__(self, event: Event) -> None:
        line, rewritten = encode_event(event)
        self.rewritten += rewritten
        self.stream.write(line + "\n")
        self.stream.flush()


def fan_out(*callbacks: OnEvent) -> OnEvent:
    """One callback calling each given one in turn (None when there is none)."""
    chosen = [callback for callback in callbacks if callback is not None]
    if not chosen:
        return None
    if len(chosen) == 1:
        return chosen[0]

    def emit(event: Event) -> None:
        for callback in chosen:
            callback(event)

    return emit
