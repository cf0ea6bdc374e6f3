"""Finding and building the states of a plan: import, look up, check the signature, construct.

Constructor parameters are filled by name from a run context (today ``sm_id`` and
``state_name``); the spec's arguments go in as keyword arguments. Every fault of user
code (an import that raises, even ``SystemExit``; a module ``__getattr__`` that raises;
a constructor that raises) becomes a problem or a :class:`StateFault`, never an escaping
exception. Standard library only: generated executors embed this module.
"""

import importlib
import inspect
import traceback
from collections.abc import Mapping
from typing import Any

from smdl.runtime.table import Plan
from smdl.runtime.text import describe

_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)


class StateFault(Exception):
    """A state could not be built or run: ``message`` for people, ``details`` a traceback or None."""

    def __init__(self, message: str, details: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.details = details


def _import(module_name: str) -> Any:
    """The module, or the exception importing it raised (KeyboardInterrupt propagates)."""
    try:
        return importlib.import_module(module_name)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 -- SystemExit from a module is a problem too
        return exc


def _class_problem(module: Any, module_name: str, class_name: str) -> tuple[Any, str | None]:
    """The class named ``class_name`` in ``module``, or why there is none."""
    if isinstance(module, BaseException):
        return None, f"cannot import module `{module_name}` ({describe(module)})"
    try:
        cls = getattr(module, class_name, None)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # noqa: BLE001 -- a module __getattr__ that raises
        return None, f"looking up `{class_name}` in module `{module_name}` raised {describe(exc)}"
    if cls is None or not callable(cls):
        return None, f"module `{module_name}` has no class `{class_name}`"
    return cls, None


def load_classes(plan: Plan, ready: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Import every state class before any state runs; all problems are reported at once."""
    modules: dict[str, Any] = {}
    classes: dict[str, Any] = {}
    problems: list[str] = []
    for name, (module_name, class_name, arguments) in plan.items():
        if name in ready:
            continue
        if module_name not in modules:
            modules[module_name] = _import(module_name)
        cls, problem = _class_problem(modules[module_name], module_name, class_name)
        if problem is None:
            mismatch = _arguments_mismatch(cls, arguments)
            problem = f"`{module_name}.{class_name}` {mismatch}" if mismatch else None
        if problem is not None:
            problems.append(f"state `{name}`: {problem}")
            continue
        classes[name] = cls
    return classes, problems


def constructor_kwargs(cls: Any, arguments: Mapping[str, Any], context: Mapping[str, Any]) -> dict[str, Any]:
    """The spec's arguments plus each ``context`` entry the constructor accepts by name.

    A context entry is given when the constructor has a parameter of that name (or
    ``**kwargs``) and the arguments do not already hold it: the spec wins.
    """
    kwargs = dict(arguments)
    parameters = _parameters(cls)
    if parameters is None:
        return kwargs
    open_ended = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    for key, value in context.items():
        named = key in parameters and parameters[key].kind in _NAMED
        if key not in kwargs and (open_ended or named):
            kwargs[key] = value
    return kwargs


def constructor_arguments(cls: Any, arguments: Mapping[str, Any], sm_id: str, state_name: str) -> dict[str, Any]:
    """The state's arguments plus ``sm_id`` and ``state_name`` where the constructor accepts them."""
    return constructor_kwargs(cls, arguments, {"sm_id": sm_id, "state_name": state_name})


def _parameters(cls: Any) -> Mapping[str, inspect.Parameter] | None:
    try:
        return inspect.signature(cls).parameters
    except Exception:  # noqa: BLE001 -- builtins, C types and odd classes may have no signature
        return None


def _arguments_mismatch(cls: Any, arguments: Mapping[str, Any]) -> str | None:
    try:
        signature = inspect.signature(cls)
    except Exception:  # noqa: BLE001 -- see _parameters: then nothing can be checked
        return None
    try:
        signature.bind(**constructor_arguments(cls, arguments, "", ""))
    except TypeError as exc:
        return f"cannot take the spec's arguments ({exc})"
    return None


class Builder:
    """Builds each state of a plan from its loaded class, on first entry.

    The run loop only asks ``build(name)`` for an object with ``execute(userdata)``; what
    the object is (a user's class, later a nested machine) is decided here. ``context``
    holds the run-wide values constructor parameters may take by name (``sm_id``; more
    later), and each state also gets its own ``state_name``.
    """

    __slots__ = ("classes", "context", "plan")

    def __init__(self, plan: Plan, classes: Mapping[str, Any], context: Mapping[str, Any]) -> None:
        self.plan = plan
        self.classes = classes
        self.context = dict(context)

    def __call__(self, name: str) -> Any:
        module_name, class_name, arguments = self.plan[name]
        cls = self.classes[name]
        try:
            return cls(**constructor_kwargs(cls, arguments, {**self.context, "state_name": name}))
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 -- a state's fault ends the run as data
            message = f"state `{name}`: constructing `{module_name}.{class_name}` raised {describe(exc)}"
            raise StateFault(message, traceback.format_exc()) from None
