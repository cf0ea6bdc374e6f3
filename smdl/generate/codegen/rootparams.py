"""The root machine's parameters in a generated executor, bound when it runs (rule R4).

The generator binds each root parameter to a :class:`RootParameter` placeholder and
composes the tree with them, so ``PLAN`` holds a placeholder wherever a parameter's value
flows (whole, through ``{ param = "N" }`` and nested machines' arguments, at any depth).
Before the first state runs, :func:`bind_plan` replaces each placeholder by the bound
value: the defaults (``PARAMETERS``) overlaid by ``--param NAME=VALUE`` or
``run(params=...)``. Values never shape the tree, so nothing else needs binding.

Embedded (by :mod:`smdl.generate.codegen.embed`) only in executors whose root declares
``[parameters]``; standard library only. ``--param`` values are parsed by the driver's
own JSON reading, exactly as ``smdl run --param`` parses them.
"""

import argparse
import json
from collections.abc import Iterable, Mapping
from typing import Any

from smdl.runtime.driver import UsageProblem, _json


class RootParameter:
    """Where the value of the root parameter ``name`` goes; never reaches a state."""

    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __repr__(self) -> str:
        return f"RootParameter({self.name!r})"


class UnknownParameter(ValueError):
    """A value for a parameter the root machine does not declare."""

    def __init__(self, name: str, sm_id: str, declared: Iterable[str]) -> None:
        known = ", ".join(f"`{n}`" for n in declared) or "none"
        super().__init__(f"machine `{sm_id}` declares no parameter `{name}` (its parameters: {known})")
        self.name = name


def parameter_values(sm_id: str, declared: Mapping[str, Any], given: Mapping[str, Any] | None) -> dict[str, Any]:
    """The root's binding: ``declared`` (the defaults) overlaid by ``given``; UnknownParameter for a name not declared."""
    values = dict(declared)
    for name, value in (given or {}).items():
        if name not in declared:
            raise UnknownParameter(name, sm_id, declared)
        values[name] = value
    return values


def bind_value(value: Any, values: Mapping[str, Any]) -> Any:
    """``value`` with every placeholder replaced by its parameter's value (whole, never looked into);
    containers are copied. Without recursion: composed values can nest deeper than the stack."""
    if isinstance(value, RootParameter):
        return values[value.name]
    if not isinstance(value, (dict, list)):
        return value
    top: list[Any] = [None]
    work: list[tuple[Any, Any, Any]] = [(value, top, 0)]
    while work:
        source, target, key = work.pop()
        if isinstance(source, RootParameter):
            target[key] = values[source.name]
        elif isinstance(source, dict):
            copy: dict[str, Any] = dict.fromkeys(source)
            target[key] = copy
            work.extend((item, copy, name) for name, item in source.items())
        elif isinstance(source, list):
            items: list[Any] = [None] * len(source)
            target[key] = items
            work.extend((item, items, index) for index, item in enumerate(source))
        else:
            target[key] = source
    return top[0]


def bind_plan(
    plan: Mapping[str, tuple[str, str, Mapping[str, Any]]], values: Mapping[str, Any]
) -> dict[str, tuple[str, str, dict[str, Any]]]:
    """``plan`` (state or path -> module, class, arguments) with its placeholders bound to ``values``."""
    return {key: (module, class_name, bind_value(dict(arguments), values))
            for key, (module, class_name, arguments) in plan.items()}


def item_problem(item: str) -> str | None:
    """What is wrong with the text of one ``--param`` option (``smdl run`` and executors say the same), or None."""
    key, equals, _ = item.partition("=")
    if not equals:
        return f"--param {item!r}: expected NAME=VALUE (no `=`), for example `--param surface=shelf`"
    if not key:
        return f"--param {item!r}: the parameter name before `=` is missing"
    return None


def add_parameter_option(parser: argparse.ArgumentParser) -> None:
    """``--param NAME=VALUE``, as ``smdl run`` offers it."""
    parser.add_argument("--param", dest="params", metavar="NAME=VALUE", action="append", default=[],
                        help="bind a parameter of the root machine (VALUE is JSON, else a string); repeatable")


def given_values(items: Iterable[str]) -> dict[str, Any]:
    """``--param NAME=VALUE`` options as a mapping (VALUE is JSON, else a string), checked item by
    item; UsageProblem with the words ``smdl run`` and executors both use.

    NAME is the text before the first ``=``: any name a spec may declare (validate refuses
    only the names holding ``=``, which no option could name).
    """
    values: dict[str, Any] = {}
    for item in items:
        problem = item_problem(item)
        if problem is not None:
            raise UsageProblem(problem)
        key, _, raw = item.partition("=")
        try:
            values[key] = _json(raw, f"--param {key}")
        except json.JSONDecodeError:
            values[key] = raw
    return values


def parse_parameters(items: Iterable[str], sm_id: str, declared: Mapping[str, Any]) -> dict[str, Any]:
    """``--param NAME=VALUE`` options as the root's binding; UsageProblem with the message ``smdl run`` gives."""
    given = given_values(items)
    try:
        return parameter_values(sm_id, declared, given)
    except UnknownParameter as exc:
        raise UsageProblem(f"--param `{exc.name}`: {exc}") from None
