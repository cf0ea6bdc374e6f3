"""The default ``experiment_server``: what ROPOD commands call on the original executor's server.

The commands poll ``is_preempt_requested()`` in their waiting loops and send progress
with ``publish_feedback(msg)``; the rest is the SimpleActionServer interface they could
call. Feedback becomes a monitoring event, the message turned into JSON as far as it goes.
Standard library only: generated executors embed this module.
"""

import math
from collections.abc import Callable, Mapping
from typing import Any

FEEDBACK_DEPTH = 8
FEEDBACK_ITEMS = 200


class ExperimentServer:
    """One run's server: preemption is read from the run's flag, feedback goes to its events."""

    def __init__(
        self,
        preempt_requested: Callable[[], bool] | None = None,
        on_feedback: Callable[[Any], Any] | None = None,
    ) -> None:
        self._preempt_requested = preempt_requested
        self._on_feedback = on_feedback
        self.status: str | None = None  # SUCCEEDED, ABORTED or PREEMPTED once a state says so
        self.result: Any = None
        self.text = ""

    def is_preempt_requested(self) -> bool:
        return bool(self._preempt_requested()) if self._preempt_requested is not None else False

    def publish_feedback(self, feedback: Any) -> None:
        if self._on_feedback is not None:
            self._on_feedback(feedback)

    def is_active(self) -> bool:
        return self.status is None

    def is_new_goal_available(self) -> bool:
        return False

    def _end(self, status: str, result: Any, text: str) -> None:
        self.status, self.result, self.text = status, result, text

    def set_succeeded(self, result: Any = None, text: str = "") -> None:
        self._end("SUCCEEDED", result, text)

    def set_aborted(self, result: Any = None, text: str = "") -> None:
        self._end("ABORTED", result, text)

    def set_preempted(self, result: Any = None, text: str = "") -> None:
        self._end("PREEMPTED", result, text)


def message_type(value: Any) -> str:
    """A message's type name: ROS's ``pkg/Name`` where the class has one, else the class name."""
    kind = getattr(type(value), "_type", None)
    return kind if type(kind) is str else type(value).__qualname__


def message_json(value: Any, depth: int = FEEDBACK_DEPTH) -> Any:
    """``value`` as plain JSON data: mappings, sequences, slots and attributes followed to ``depth``.

    Never raises: what cannot be followed (a cycle, too deep, no attributes) becomes a short
    text; non-finite floats and bytes become text too.
    """
    return _feedback_value(value, depth, set())


def _feedback_value(value: Any, depth: int, path: set) -> Any:
    if value is None or isinstance(value, (bool, int)):
        return value
    if isinstance(value, str):
        return str.__str__(value)
    if isinstance(value, float):
        return value if math.isfinite(value) else repr(value)
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).decode("utf-8", "backslashreplace")
    if id(value) in path:
        return f"<cycle: {type(value).__name__}>"
    if depth <= 0:
        return f"<{type(value).__name__}>"
    path = path | {id(value)}
    if isinstance(value, Mapping):
        items = list(value.items())[:FEEDBACK_ITEMS]
        return {str(key): _feedback_value(item, depth - 1, path) for key, item in items}
    if isinstance(value, (list, tuple)):
        return [_feedback_value(item, depth - 1, path) for item in value[:FEEDBACK_ITEMS]]
    if isinstance(value, (set, frozenset)):
        return sorted((_feedback_value(item, depth - 1, path) for item in list(value)[:FEEDBACK_ITEMS]), key=repr)
    fields = _message_fields(value)
    if fields is not None:
        return {name: _feedback_value(item, depth - 1, path) for name, item in fields}
    return _short_repr(value)


def _message_fields(value: Any) -> list[tuple[str, Any]] | None:
    """Public slots (ROS messages) or instance attributes; None for an object with neither."""
    names: list[str] = []
    for klass in type(value).__mro__:
        slots = klass.__dict__.get("__slots__", ())
        names.extend([slots] if isinstance(slots, str) else slots)
    try:
        names.extend(vars(value))
    except TypeError:
        pass
    public = [name for name in dict.fromkeys(names) if not name.startswith("_")]
    if not public:
        return None
    fields = []
    for name in public[:FEEDBACK_ITEMS]:
        try:
            fields.append((name, getattr(value, name)))
        except Exception:  # noqa: BLE001, S112 -- an unreadable attribute is left out
            continue
    return fields


def _short_repr(value: Any) -> str:
    try:
        return repr(value)[:200]
    except Exception:  # noqa: BLE001 -- a repr that raises still gives a name
        return f"<{type(value).__name__}>"
