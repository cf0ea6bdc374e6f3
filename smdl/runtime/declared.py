"""Outcomes a state declares, and how they disagree with the spec's transitions.

SMACH states declare theirs on the instance (``get_registered_outcomes()``, which
``smdl.State`` has too); an ``smdl.State`` subclass may also declare them on the class
(``outcomes = (...)``), which is read before any instance exists. Any other attribute
named ``outcomes`` declares nothing. Where nothing is declared, nothing is checked.
"""

from collections.abc import Iterable, Mapping
from typing import Any


def class_outcomes(cls: Any) -> tuple[str, ...] | None:
    """Outcomes declared on the class itself (before any instance exists), else None."""
    try:
        if getattr(cls, "_smdl_state", False) is not True:
            return None  # SMACH states declare theirs per instance: known once built
        return _outcome_names(getattr(cls, "outcomes", None))
    except Exception:  # noqa: BLE001 -- a class that cannot be asked declares nothing
        return None


def instance_outcomes(state: Any) -> tuple[str, ...] | None:
    """Outcomes a built state declares, else None (also when asking it raises)."""
    try:
        registered = getattr(state, "get_registered_outcomes", None)
        if callable(registered):  # SMACH keeps them in a set: sorted, for stable messages
            return _outcome_names(sorted(registered()))
        return None
    except Exception:  # noqa: BLE001 -- a broken declaration declares nothing
        return None


def _outcome_names(value: Any) -> tuple[str, ...] | None:
    if isinstance(value, (list, tuple, set, frozenset)) and value and all(type(v) is str for v in value):
        return tuple(sorted(value)) if isinstance(value, (set, frozenset)) else tuple(value)
    return None


def state_problems(name: str, state: Any, row: Mapping[str, str], what: str) -> list[str]:
    """The outcome problems of a built state (none when it declares nothing)."""
    declared = instance_outcomes(state)
    return outcome_problems(name, what, declared, row) if declared else []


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
