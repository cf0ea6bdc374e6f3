"""Monitoring events as strict JSON lines, whatever the states left in userdata.

The fast path is one call of a prebuilt ``json.JSONEncoder``. When it fails (a value
that refers to itself, an int too long to print, NaN or infinity, an object whose
``__repr__`` raises, nesting deeper than JSON can hold) the event is first turned into plain JSON values with the
rules below, so an events file is always valid JSON and the final ``finished`` event
is always written:

- non-finite floats become the strings ``"NaN"``, ``"Infinity"``, ``"-Infinity"``;
- tuples, sets and frozensets become lists; other objects their ``repr``;
- a container met again inside itself becomes ``"<circular reference>"``, one nested
  deeper than ``MAX_DEPTH`` becomes ``"<nested too deeply>"``, an int too long to print
  ``"<int of N bits>"``, an object whose repr raises a description of it.

Writing (:class:`EventWriter`): one prebuilt encoder, one write per line. A text that
UTF-8 cannot hold (a lone surrogate, as ``os.listdir`` gives for a name that is not
UTF-8) is written as its JSON escape (``\\udce9``), which reads back as the same text.
An events file is written unbuffered, one ``write`` per line, so a crash loses no event;
a write that fails part-way through a line (a full disk) is undone, so the file never
ends in half a line.

Standard library only: generated executors embed this module.
"""

import errno
import io
import json
import math
import os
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


_ENCODE = json.JSONEncoder(default=_fallback, ensure_ascii=False, allow_nan=False).encode
_ENCODE_PLAIN = json.JSONEncoder(ensure_ascii=False, allow_nan=False).encode


def encode_event(event: Event) -> tuple[str, bool]:
    """The event's JSON line, and whether values had to be rewritten by the rules above."""
    try:
        return _ENCODE(event), False
    except Exception:  # noqa: BLE001 -- anything a value can do wrong: write it the slow, safe way
        return _ENCODE_PLAIN(plain_json(event)), True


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
    """Writes each event as one JSON line, so a crash loses none.

    ``stream`` is a text stream (standard output: each line is written, then flushed) or a
    raw binary file (``open(path, "wb", buffering=0)``, whose ``write`` may write less than
    it was given): each line is then one ``write``, finished if it came out short, and
    undone (the file truncated back to its last whole line) when a write fails part-way.
    ``rewritten`` counts the events whose values had to be rewritten to be strict JSON.
    """

    def __init__(self, stream: Any) -> None:
        self.stream = stream
        self.rewritten = 0
        self.size = 0  # bytes of whole lines written (binary files)
        self._text = not isinstance(stream, (io.RawIOBase, io.BufferedIOBase))
        self.tap: Callable[[Event, str], Any] | None = None  # given each event and its line once written

    def __call__(self, event: Event) -> None:
        try:
            line = _ENCODE(event)
        except Exception:  # noqa: BLE001 -- see encode_event
            line = _ENCODE_PLAIN(plain_json(event))
            self.rewritten += 1
        if self._text:
            self._write_text(line)
        else:
            data = (line + "\n").encode("utf-8", "backslashreplace")  # a lone surrogate as its JSON escape
            try:
                written = self.stream.write(data)
                if written != len(data):
                    self._finish(data, written)
            except BaseException:
                self.undo()
                raise
            self.size += len(data)
        if self.tap is not None:
            self.tap(event, line)

    def _write_text(self, line: str) -> None:
        text = line.encode("utf-8", "backslashreplace").decode("utf-8") + "\n"  # lone surrogates escaped
        try:
            self.stream.write(text)
        except UnicodeEncodeError:  # a stream that is not UTF-8 and cannot hold this text: JSON escapes
            self.stream.write(json.dumps(json.loads(text), ensure_ascii=True) + "\n")
        self.stream.flush()

    def _finish(self, data: bytes, written: int | None) -> None:
        """Write the rest of a line that came out short (OSError when nothing more goes)."""
        done = written or 0
        while done < len(data):
            more = self.stream.write(data[done:])
            if not more:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            done += more

    def undo(self) -> None:
        """Cut the file back to its last whole line (after a write failed part-way)."""
        try:
            self.stream.truncate(self.size)
            self.stream.seek(self.size)
        except (OSError, ValueError, AttributeError):  # a pipe or a device: nothing to cut
            pass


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
