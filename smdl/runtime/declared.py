"""Outcomes a state declares, and how they disagree with the spec's transitions.

SMACH states declare theirs on the instance (``get_registered_outcomes()``); an
``smdl.State`` subclass may declare them on the class (``outcomes = (...)``). Where
nothing is declared, nothing is checked.
"""

from collections.abc import Iterable, Mapping
from typing import Any


def class_outcomes(cls: Any) -> tuple[str, ...] | None:
    """Outcomes declared on the class itself (before any instance exists), else None."""
    if callable(getattr(cls, "get_registered_outcomes", None)):
        return None  # declared per instance: known once it is built
    return _names(getattr(cls, "outcomes", None))


def instance_outcomes(state: Any) -> tuple[str, ...] | None:
    """Outcomes a built state declares, else None."""
    registered = getattr(state, "get_registered_outcomes", None)
    if callable(registered):
        try:
            return _names(list(registered())) or None
        except Exception:  # noqa: BLE001 -- a broken declaration declares nothing
            return None
    return _names(getattr(state, "outcomes", None))


def _names(value: Any) -> tuple[str, ...] | None:
    if isinstance(value, (list, tuple, set, frozenset)) and value and all(isinstance(v, str) for v in value):
        return tuple(sorted(value)) if isinstance(value, (set, frozenset)) else tuple(value)
    return None


def outcome_problems(state: str, what: str, declared: Iterable[str], row: Mapping[str, str]) -> list[str]:
    """A transition for an undeclared outcome, and a declared outcome without a transition."""
    declared = tuple(declared)
    listed = ", ".join(f"`{name}`" for name in declared)
    problems = [
        f"state `{state}`: transition for outcome `{outcome}`, which `{what}` never declares "
        f"(it declares {listed})"
        for outcome in row if outcome not in declared
    ]
    problems += [
        f"state `{state}`: `{what}` declares outcome `{outcome}`, but the state has no transition for it"
        for outcome in declared if outcome not in row
    ]
    return problems
