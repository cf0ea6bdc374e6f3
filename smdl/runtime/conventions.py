"""Constructor conventions: fill a state class's parameters by name from a run context.

Kept free of smdl imports, third-party imports and ``from __future__`` imports: the
generated executors embed this module's source.
"""

import inspect
from collections.abc import Mapping
from typing import Any

# Names every run context holds; a user's context may add more or replace these.
CONTEXT_NAMES = ("name", "state_name", "sm_id", "experiment_server", "save_sm_state")
# Context entries that also go into ``**kwargs`` (the mas classes read them from there).
KWARGS_NAMES = ("sm_id", "state_name")

_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


def run_context(sm_id: str, state_name: str, server: Any, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The run context of one state: the built-in entries, then the user's on top."""
    context: dict[str, Any] = {
        "name": state_name,
        "state_name": state_name,
        "sm_id": sm_id,
        "experiment_server": server,
        "save_sm_state": False,
    }
    if extra:
        context.update(extra)
    return context


def parameters_of(cls: Any) -> Mapping[str, inspect.Parameter] | None:
    try:
        return inspect.signature(cls).parameters
    except (TypeError, ValueError):  # builtins and C types may have no signature
        return None


def constructor_call(cls: Any, arguments: Mapping[str, Any], context: Mapping[str, Any]) -> tuple[list, dict]:
    """Positional and keyword arguments for ``cls(...)``.

    The spec's ``arguments`` always win; the context fills, by name, the parameters the
    arguments leave open (positional-only ones positionally), and gives ``**kwargs`` only
    ``sm_id`` and ``state_name``.
    """
    kwargs = dict(arguments)
    parameters = parameters_of(cls)
    if parameters is None:
        return [], kwargs
    positional: list = []
    named = set()
    open_ended = False
    for parameter in parameters.values():
        if parameter.kind is inspect.Parameter.VAR_KEYWORD:
            open_ended = True
        elif parameter.kind is inspect.Parameter.POSITIONAL_ONLY:
            if parameter.name in kwargs:
                positional.append(kwargs.pop(parameter.name))
            elif parameter.name in context:
                positional.append(context[parameter.name])
            else:
                break  # later positional-only parameters cannot be reached
        elif parameter.kind in _NAMED:
            named.add(parameter.name)
            if parameter.name not in kwargs and parameter.name in context:
                kwargs[parameter.name] = context[parameter.name]
    if open_ended:
        for key in KWARGS_NAMES:
            if key not in kwargs and key not in named and key in context:
                kwargs[key] = context[key]
    return positional, kwargs


def construction_problem(cls: Any, arguments: Mapping[str, Any], context: Mapping[str, Any]) -> str | None:
    """Why ``cls`` cannot be built from ``arguments`` and ``context`` (None when it can)."""
    parameters = parameters_of(cls)
    if parameters is None:
        return None
    positional, kwargs = constructor_call(cls, arguments, context)
    missing = [
        p.name for index, p in enumerate(parameters.values())
        if p.default is inspect.Parameter.empty
        and p.kind not in (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
        and p.name not in kwargs
        and not (p.kind is inspect.Parameter.POSITIONAL_ONLY and index < len(positional))
    ]
    if missing:
        names = ", ".join(f"`{name}`" for name in missing)
        return f"needs {names}, which neither the spec's arguments nor the run context supply"
    try:
        inspect.signature(cls).bind(*positional, **kwargs)
    except TypeError as exc:
        return f"cannot take the spec's arguments ({exc})"
    return None
