"""Python source for TOML values, so spec data reaches generated code only as literals.

``repr`` is not enough on its own: ``repr(float("inf"))`` is ``inf`` (a name) and a
TOML datetime's repr needs the ``datetime`` module. Every value is rebuilt here from
its parts, so no text of the spec is ever pasted into code.

TOML allows arrays and tables nested deeper than Python's parser accepts brackets
(about 200 levels: "too many nested parentheses"). A value nested deeper than ``CHUNK``
levels is written as a flat construction instead: one generator expression whose ``for``
clauses bind every ``CHUNK``-th level to a name local to it, so no part nests more than
``CHUNK`` brackets and at most eight clauses are needed for TOML's 400 levels:
``next({"a": _v1} for (_v0,) in [([...],)] for (_v1,) in [([_v0],)])``. It needs no
import, leaks no name, and keeps datetimes and infinities exact like the plain literal.
"""

from __future__ import annotations

import datetime
import math

from smdl.generate.codegen.rootparams import RootParameter

CHUNK = 50
_MOMENTS = (datetime.datetime, datetime.date, datetime.time)


def python_literal(value) -> str:
    """An expression that evaluates to ``value`` (str, int, float, bool, datetime, list, dict, and a
    root parameter's placeholder, for executors that carry :mod:`smdl.generate.codegen.rootparams`)."""
    heights = _heights(value)
    if heights.get(id(value), 0) <= CHUNK:
        return _literal(value, {})
    names: dict[int, str] = {}
    clauses = []
    for level in _levels(value, heights):
        sources = [_literal(node, names) for node in level]
        targets = []
        for node in level:
            names[id(node)] = f"_v{len(names)}"
            targets.append(names[id(node)])
        clauses.append(f"for ({', '.join(targets)},) in [({', '.join(sources)},)]")
    return f"next({_literal(value, names)} {' '.join(clauses)})"


def _literal(value, names: dict[int, str]) -> str:
    """The plain literal; a container already in ``names`` is written as its variable."""
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        return repr(int(value))
    if isinstance(value, float):
        return _float(value)
    if isinstance(value, str):
        return repr(str(value))
    if names and isinstance(value, (list, tuple, dict)) and id(value) in names:
        return names[id(value)]
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_literal(item, names) for item in value) + "]"
    if isinstance(value, dict):
        items = (f"{str(key)!r}: {_literal(item, names)}" for key, item in value.items())
        return "{" + ", ".join(items) + "}"
    if isinstance(value, _MOMENTS):
        return _moment(value)
    if isinstance(value, RootParameter):  # bound when the executor runs (smdl.generate.codegen.rootparams)
        return f"RootParameter({_literal(value.name, names)})"
    raise TypeError(f"no Python literal for a value of type {type(value).__name__}")


def _children(value) -> list:
    if isinstance(value, dict):
        return list(value.values())
    if isinstance(value, (list, tuple)):
        return list(value)
    return []


def _heights(value) -> dict[int, int]:
    """Each container's height (levels of containers below and including it), without recursion."""
    heights: dict[int, int] = {}
    stack = [(value, False)]
    while stack:
        node, done = stack.pop()
        kids = [kid for kid in _children(node) if isinstance(kid, (list, tuple, dict))]
        if done:
            heights[id(node)] = 1 + max((heights[id(kid)] for kid in kids), default=0)
        elif isinstance(node, (list, tuple, dict)):
            stack.append((node, True))
            stack.extend((kid, False) for kid in kids)
    return heights


def _levels(value, heights: dict[int, int]) -> list[list]:
    """The containers below the root whose height is a multiple of CHUNK, grouped by height, lowest first.

    Containers of one height never hold each other, so each group is built in one step
    from the groups before it.
    """
    groups: dict[int, list] = {}
    stack = [value]
    while stack:
        node = stack.pop()
        height = heights.get(id(node), 0)
        if node is not value and height and height % CHUNK == 0:
            groups.setdefault(height, []).append(node)
        stack.extend(reversed(_children(node)))
    return [groups[height] for height in sorted(groups)]


def needs_datetime(value) -> bool:
    """Whether the literal of ``value`` refers to the ``datetime`` module."""
    stack = [value]
    while stack:
        node = stack.pop()
        if isinstance(node, _MOMENTS):
            return True
        stack.extend(_children(node))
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
