"""Python source for TOML values, so spec data reaches generated code only as literals.

``repr`` is not enough on its own: ``repr(float("inf"))`` is ``inf`` (a name) and a
TOML datetime's repr needs the ``datetime`` module. Every value is rebuilt here from
its parts, so no text of the spec is ever pasted into code.
"""

from __future__ import annotations

import datetime
import math


def python_literal(value) -> str:
    """An expression that evaluates to ``value`` (str, int, float, bool, datetime, list, dict)."""
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(int(value))
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, str):
        return repr(str(value))
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(python_literal(item) for item in value) + "]"
    if isinstance(value, dict):
        items = (f"{str(key)!r}: {python_literal(item)}" for key, item in value.items())
        return "{" + ", ".join(items) + "}"
    if isinstance(value, (datetime.datetime, datetime.date, datetime.time)):
        return _moment(value)
    raise TypeError(f"no Python literal for a value of type {type(value).__name__}")


def needs_datetime(value) -> bool:
    """Whether the literal of ``value`` refers to the ``datetime`` module."""
    if isinstance(value, (datetime.datetime, datetime.date, datetime.time)):
        return True
    if isinstance(value, (list, tuple)):
        return any(needs_datetime(item) for item in value)
    if isinstance(value, dict):
        return any(needs_datetime(item) for item in value.values())
    return False


def _float(value: float) -> str:
    if math.isnan(value):
        return 'float("nan")'
    if math.isinf(value):
        return 'float("inf")' if value > 0 else 'float("-inf")'
    return repr(float(value))


def _moment(value) -> str:
    if isinstance(value, datetime.datetime):
        parts = [value.year, value.month, value.day, value.hour, value.minute, value.second, value.microsecond]
        kind = "datetime"
    elif isinstance(value, datetime.date):
        parts = [value.year, value.month, value.day]
        kind = "date"
    else:
        parts = [value.hour, value.minute, value.second, value.microsecond]
        kind = "time"
    text = ", ".join(str(int(part)) for part in parts)
    offset = value.utcoffset() if kind != "date" else None
    if offset is not None:
        text += f", tzinfo=datetime.timezone(datetime.timedelta(seconds={int(offset.total_seconds())}))"
    return f"datetime.{kind}({text})"
