"""Reading event lines as a store takes them: each line checked on its own, never an exception."""

from __future__ import annotations

import json
import math
from typing import Any

MAX_NAME = 256  # run ids, machine and state names, event kinds: longer ones are refused
MAX_SEQ = 2**62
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
    if not isinstance(stamp, (int, float)) or isinstance(stamp, bool) or not math.isfinite(stamp):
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
