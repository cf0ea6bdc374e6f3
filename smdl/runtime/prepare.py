"""Getting the states of a table ready: outcome checks, eager construction, first entry.

What a state object declares is read here (its outcomes, its userdata keys) and checked
against the spec before it runs. Standard library only: generated executors embed it.
"""

import traceback
from collections.abc import Callable, Mapping
from typing import Any

from smdl.runtime.declared import class_outcomes, outcome_problems, state_problems
from smdl.runtime.loading import StateFault
from smdl.runtime.table import Table
from smdl.runtime.text import describe

UNDESCRIBED = object()  # a transition target that is neither described nor an outcome (--legacy)


def what_builds(table: Table, name: str, state: Any) -> str:
    """``module.Class`` of state ``name`` (the object's class name for a ready object)."""
    module_name, class_name, _ = table.plan.get(name, ("", type(state).__qualname__, {}))
    return f"{module_name}.{class_name}" if module_name else class_name


def call_quietly(state: Any, method: str) -> Any:
    """``state.method()`` if it has one; None, also when it raises (preemption must go on)."""
    try:
        call = getattr(state, method, None)
        return call() if callable(call) else None
    except Exception:  # noqa: BLE001 -- a state's preemption hooks cannot stop the run's own
        return None


def first_entry(table: Table, instances: dict[str, Any], build: Callable[[str], Any],
                view: Callable[[str, Any], Any], name: str) -> tuple[Any, Any]:
    """The state object at its first entry (built if need be, its outcomes checked) and the
    userdata it is given. Raises StateFault for anything wrong with it."""
    state = instances.get(name, UNDESCRIBED)
    if state is UNDESCRIBED:
        raise StateFault(f"state `{name}` is listed in `states` but never described: it cannot run")
    if state is None:
        state = instances[name] = build(name)
        problems = state_problems(name, state, table.transitions[name], what_builds(table, name, state))
        if problems:
            raise StateFault("; ".join(problems))
    try:
        return state, view(name, state)
    except Exception as exc:  # noqa: BLE001 -- its get_registered_*_keys() raised
        raise StateFault(f"state `{name}`: reading its userdata keys raised {describe(exc)}",
                         traceback.format_exc()) from None


def declared_problems(table: Table, classes: Mapping[str, Any], ready: Mapping[str, Any]) -> list[str]:
    """Outcomes declared on the classes (and by ready objects) that disagree with the transitions."""
    problems: list[str] = []
    for name, row in table.transitions.items():
        if name in ready:
            problems += state_problems(name, ready[name], row, what_builds(table, name, ready[name]))
        elif name in classes:
            declared = class_outcomes(classes[name])
            if declared:
                problems += outcome_problems(name, what_builds(table, name, None), declared, row)
    return problems


def build_all(table: Table, instances: dict[str, Any], build: Callable[[str], Any]) -> StateFault | None:
    """``construct = "eager"``: build every state now and check what each declares.

    All faults and problems are gathered into one StateFault (None when every state is fine).
    """
    faults: list[StateFault] = []
    problems: list[str] = []
    for name in table.transitions:
        if instances.get(name) is not None:
            continue
        try:
            instances[name] = build(name)
        except StateFault as fault:
            faults.append(fault)
            continue
        problems += state_problems(name, instances[name], table.transitions[name], what_builds(table, name, None))
    if faults:
        details = faults[0].details if len(faults) == 1 else None
        return StateFault("; ".join(fault.message for fault in faults), details)
    if problems:
        return StateFault("; ".join(problems))
    return None
