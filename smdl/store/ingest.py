"""Reading event lines as a store takes them: each line checked on its own, never an exception."""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from itertools import compress, count
from typing import Any

MAX_NAME = 256  # run ids, machine and state names, event kinds: longer ones are refused
MAX_SEQ = 2**62  # seqs are below it; a whole-number stamp lies within it either side (a store's column takes it)
MAX_PATH = 4096  # a state's path as the `events.state` column keeps it (the body keeps it whole)


def _scanner() -> Any:
    """The standard library's C scanner of a JSON value (what ``json.loads`` calls, without its two
    Python layers around it), or None where this Python has none."""
    try:
        from json.scanner import c_make_scanner  # type: ignore[attr-defined]
    except ImportError:
        return None
    return c_make_scanner(json.JSONDecoder()) if c_make_scanner is not None else None


_SCAN = _scanner()


def loads(text: str) -> Any:
    """``json.loads(text)`` for a text without surrounding white space: the C scanner when the whole
    text is one value, else ``json.loads`` itself (so a bad line gets json's own error message)."""
    if _SCAN is not None:
        try:
            value, end = _SCAN(text, 0)
        except RecursionError:
            raise
        except (StopIteration, ValueError):
            end = -1
        if end == len(text):
            return value
    return json.loads(text)


def _name(value: Any) -> bool:
    return isinstance(value, str) and 0 < len(value) <= MAX_NAME


def parse(raw: str | bytes) -> tuple[dict[str, Any], str] | str:
    """``(event, body)`` of one JSON line, or the reason it cannot be stored."""
    utf8 = isinstance(raw, bytes)  # a text decoded from UTF-8 holds no lone surrogate: no need to check it
    if isinstance(raw, bytes):
        try:
            raw = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            return f"not UTF-8 (byte {exc.start})"
    body = raw.strip()
    try:
        event = loads(body)
    except RecursionError:
        return "JSON nested too deeply"
    except ValueError as exc:
        return f"not JSON ({exc})"[:200]
    if not isinstance(event, dict):
        return "not a JSON object"
    kind = event.get("event")
    if not _name(kind):
        return "no `event` name (a text of 1-256 characters)"
    seq = event.get("seq")
    if type(seq) is not int or not 0 <= seq < MAX_SEQ:
        return "no `seq` (a whole number from 0)"
    stamp = event.get("stamp")
    if not (type(stamp) is float and math.isfinite(stamp) or type(stamp) is int and -MAX_SEQ < stamp < MAX_SEQ):
        return "no `stamp` (a finite number)"
    run_id = event.get("run_id")
    if run_id is not None and not _name(run_id):
        return "`run_id` is not a text of 1-256 characters"
    if kind in ("started", "finished") and not _name(event.get("sm_id")):
        return f"a `{kind}` event needs `sm_id` (a text of 1-256 characters)"
    state = event.get("state")
    if state is not None and not _name(state):
        return "`state` is not a text of 1-256 characters"
    if not utf8:
        try:
            body.encode("utf-8")
        except UnicodeEncodeError:  # a lone surrogate in the text: store the escaped form
            body = json.dumps(event, ensure_ascii=True)
    return event, body


_FAST: list[Any] = []  # [orjson.loads or None], looked up once, at the first batch of lines


def _fast_loads() -> Any:
    """``orjson.loads`` when orjson is installed (the ``monitor`` extra brings it: it reads a line
    about four times faster than ``json``), else None. It takes strict RFC 8259 JSON only, a subset
    of what ``json.loads`` takes (what it refuses goes to :func:`parse`), to the same values but for
    one: a whole number beyond 64 bits comes out as a float. Where a store reads such a number
    (``seq``, ``stamp``) the check sends the line to :func:`parse`; elsewhere the store keeps the
    line's own text, so what it stores is the same."""
    if not _FAST:
        try:
            import orjson
        except ImportError:
            _FAST.append(None)
        else:
            _FAST.append(orjson.loads)
    return _FAST[0]


def _text(raw: Any) -> str | None:
    """A line's stripped text for the fast reader, or None for :func:`parse` to take."""
    if type(raw) is bytes:
        try:
            return raw.decode("utf-8").strip()
        except UnicodeDecodeError:
            return None
    if type(raw) is str and raw.isascii():  # else it may hold a lone surrogate: parse() checks it
        return raw.strip()
    return None


def _read(read: Any, text: str | None) -> Any:
    if not text:
        return None
    try:
        return read(text)
    except (ValueError, RecursionError):
        return None


def parse_lines(lines: Iterable[Any]) -> tuple[list[tuple[int, dict[str, Any], str]], list[tuple[int, str]]]:
    """:func:`parse` of every line: ``(line number, event, body)`` of each line taken, in order, and
    ``(line number, reason)`` of each refused; blank lines are skipped, numbers count from 1.

    The same outcome as :func:`parse` line by line (a test holds them together), in a few passes of
    comprehensions: every line decoded, read by the fast reader, and its fields checked as
    :func:`parse` checks them. A line any of that does not take (not UTF-8, not JSON to the fast
    reader, a field missing or of a wrong type, a text that may hold a lone surrogate) goes to
    :func:`parse` itself, which takes it or says why not."""
    lines = lines if isinstance(lines, list) else list(lines)
    read = _fast_loads() or loads
    texts: list[Any]
    events: list[Any]
    try:
        texts = [raw.decode("utf-8").strip() for raw in lines]
    except (AttributeError, UnicodeDecodeError):  # text lines, or a line that is not UTF-8
        texts = [_text(raw) for raw in lines]
    try:
        events = [read(text) if text else None for text in texts]
    except (ValueError, RecursionError):  # a bad line: each on its own
        events = [_read(read, text) for text in texts]
    # a stamp within +-MAX_SEQ (a number NaN and the infinities are not within): parse() takes any other
    good = [type(e) is dict
            and type(kind := e.get("event")) is str and 0 < len(kind) <= MAX_NAME
            and type(seq := e.get("seq")) is int and 0 <= seq < MAX_SEQ
            and (type(stamp := e.get("stamp")) is float or type(stamp) is int) and -MAX_SEQ < stamp < MAX_SEQ
            and ((run_id := e.get("run_id")) is None or type(run_id) is str and 0 < len(run_id) <= MAX_NAME)
            and ((state := e.get("state")) is None or type(state) is str and 0 < len(state) <= MAX_NAME)
            and (kind != "started" and kind != "finished"
                 or type(sm_id := e.get("sm_id")) is str and 0 < len(sm_id) <= MAX_NAME)
            for e in events]
    taken: list[tuple[int, dict[str, Any], str]] = list(compress(zip(count(1), events, texts), good))
    refused: list[tuple[int, str]] = []
    if len(taken) == len(lines):
        return taken, refused
    late = False
    for index in [index for index, ok in enumerate(good) if not ok]:  # the slow path, line by line
        raw = lines[index]
        if not isinstance(raw, (str, bytes)):
            refused.append((index + 1, "not a line of text"))
            continue
        if not raw.strip():  # blank, as a store's loop over lines has always seen it
            continue
        parsed = parse(raw)
        if isinstance(parsed, str):
            refused.append((index + 1, parsed))
        else:
            taken.append((index + 1, *parsed))
            late = True
    if late:
        taken.sort(key=_number)
    return taken, refused


def one_run(taken: list[tuple[int, dict[str, Any], str]], run_id: str | None) -> str | None:
    """The run every one of these lines belongs to when that is plain without a walk over them (a
    sender's batch: the lines of the run its ``X-Smdl-Run`` names), else None. The rule it shortens:
    a line belongs to its own ``run_id``, else to the run of the last ``started`` before it, else to
    ``run_id``."""
    if not taken:
        return None
    named = {item[1].get("run_id") for item in taken}
    named.discard(None)
    if run_id is not None:
        return run_id if not named or named == {run_id} else None
    first = taken[0][1]
    if len(named) == 1 and first["event"] == "started" and first.get("run_id") in named:
        return first["run_id"]  # type: ignore[no-any-return]
    return None


def _number(item: tuple[int, dict[str, Any], str]) -> int:
    return item[0]


def state_of(event: dict[str, Any]) -> str | None:
    """The state an event names, as a path (``PICK/GRASP``) when it carries one."""
    path = event.get("path")
    if isinstance(path, list) and path and all(isinstance(part, str) for part in path):
        return "/".join(path)[:MAX_PATH]
    state = event.get("state")
    return state if isinstance(state, str) else None


def target_of(event: dict[str, Any]) -> str | None:
    """Where a ``transition`` event goes, as a path beside its source; None when it stops."""
    target = event.get("target")
    if not isinstance(target, str):
        return None
    path = event.get("path")
    if isinstance(path, list) and len(path) > 1 and all(isinstance(part, str) for part in path):
        return "/".join([*path[:-1], target])[:MAX_PATH]
    return target
