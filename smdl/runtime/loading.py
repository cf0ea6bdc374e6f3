"""Finding and building the states of a plan: import, look up, check the signature, construct.

Constructor parameters are filled by name from a run context (``name``, ``state_name``,
``sm_id``, ``experiment_server``, ``save_sm_state`` and the user's entries); the spec's
arguments go in as keyword arguments and win. Every fault of user
code (an import that raises, even ``SystemExit``; a module ``__getattr__`` that raises;
a constructor that raises) becomes a problem or a :class:`StateFault`, never an escaping
exception. Standard library only: generated executors embed this module.
"""

import importlib
import inspect
import traceback
from collections.abc import Callable, Mapping
from typing import Any

from smdl.runtime.experiment import ExperimentServer
from smdl.runtime.table import Plan
from smdl.runtime.text import describe

_NAMED = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
# The names every run context holds (a user's context may add more or replace these),
# and those that also go into ``**kwargs``.
CONTEXT_NAMES = ("name", "state_name", "sm_id", "experiment_server", "save_sm_state")
KWARGS_NAMES = ("sm_id", "state_name")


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


def load_classes(
    plan: Plan, ready: Mapping[str, Any], context: Mapping[str, Any] | None = None
) -> tuple[dict[str, Any], list[str]]:
    """Import every state class before any state runs; all problems are reported at once.

    Each class's signature is checked against the state's arguments and ``context`` (the
    run context's names: a parameter neither supplies is a problem).
    """
    names = context if context is not None else run_context("", "")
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
            mismatch = construction_problem(cls, arguments, {**names, "name": name, "state_name": name})
            problem = f"`{module_name}.{class_name}` {mismatch}" if mismatch else None
        if problem is not None:
            problems.append(f"state `{name}`: {problem}")
            continue
        classes[name] = cls
    return classes, problems


def run_context(sm_id: str, state_name: str, server: Any = None, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The run context of one state: the built-in names, then the user's entries on top."""
    context: dict[str, Any] = {
        "name": state_name,
        "state_name": state_name,
        "sm_id": sm_id,
        "experiment_server": server if server is not None else ExperimentServer(),
        "save_sm_state": False,
    }
    if extra:
        context.update(extra)
    return context


def constructor_call(cls: Any, arguments: Mapping[str, Any], context: Mapping[str, Any]) -> tuple[list, dict]:
    """Positional and keyword arguments for ``cls(...)``.

    The spec's ``arguments`` always win; the context fills, by name, the parameters the
    arguments leave open (positional-only ones positionally), and gives ``**kwargs`` only
    :data:`KWARGS_NAMES` (the mas classes read ``sm_id`` and ``state_name`` from there).
    """
    kwargs = dict(arguments)
    parameters = _parameters(cls)
    if parameters is None:
        return [], kwargs
    positional: list = []
    named = set()
    open_ended = False
    for index, parameter in enumerate(parameters.values()):
        if parameter.kind is inspect.Parameter.VAR_KEYWORD:
            open_ended = True
        elif parameter.kind is inspect.Parameter.POSITIONAL_ONLY:
            if len(positional) < index:
                continue  # an earlier one could not be filled: these cannot be reached
            if parameter.name in kwargs:
                positional.append(kwargs.pop(parameter.name))
            elif parameter.name in context:
                positional.append(context[parameter.name])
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
    parameters = _parameters(cls)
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
    except Exception:  # noqa: BLE001 -- see _parameters: then nothing can be checked
        return None
    return None


def constructor_arguments(cls: Any, arguments: Mapping[str, Any], sm_id: str, state_name: str) -> dict[str, Any]:
    """The keyword arguments smdl builds ``cls`` with: the state's arguments, then the run
    context's names the constructor takes (a fresh :class:`ExperimentServer` among them)."""
    return constructor_call(cls, arguments, run_context(sm_id, state_name))[1]


def _parameters(cls: Any) -> Mapping[str, inspect.Parameter] | None:
    try:
        return inspect.signature(cls).parameters
    except Exception:  # noqa: BLE001 -- builtins, C types and odd classes may have no signature
        return None


class Builder:
    """Builds each state of a plan from its loaded class, on first entry (or all at once).

    The run loop only asks ``build(name)`` for an object with ``execute(userdata)``; what
    the object is (a user's class, later a nested machine) is decided here. Constructor
    parameters come from the run context of :func:`run_context`: this run's ``sm_id``
    and ``experiment_server``, the state's own ``name``, then the user's ``extra`` entries.
    """

    __slots__ = ("bridge", "classes", "extra", "plan", "server", "sm_id")

    def __init__(
        self, plan: Plan, classes: Mapping[str, Any], sm_id: str, server: Any = None,
        extra: Mapping[str, Any] | None = None, bridge: Callable[[], Any] | None = None,
    ) -> None:
        self.plan = plan
        self.classes = classes
        self.sm_id = sm_id
        self.server = server if server is not None else ExperimentServer()
        # a run that keeps checkpoints (``smdl run --store``): mas' states are asked to save theirs
        self.extra = {"save_sm_state": True, **(extra or {})} if bridge is not None else dict(extra or {})
        self.bridge = bridge

    def context(self, name: str) -> dict[str, Any]:
        return run_context(self.sm_id, name, self.server, self.extra)

    def __call__(self, name: str) -> Any:
        module_name, class_name, arguments = self.plan[name]
        cls = self.classes[name]
        try:
            positional, kwargs = constructor_call(cls, arguments, self.context(name))
            state = cls(*positional, **kwargs)
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # noqa: BLE001 -- a state's fault ends the run as data
            message = f"state `{name}`: constructing `{module_name}.{class_name}` raised {describe(exc)}"
            raise StateFault(message, traceback.format_exc()) from None
        if self.bridge is not None:
            bridge_saving(state, self.bridge)
        return state


def bridge_saving(state: Any, bridge: Callable[[], Any]) -> None:
    """mas_execution_manager's ``save_current_state()`` of ``state`` also calls ``bridge`` (which
    writes a checkpoint), then does what it did; a state without one, or whose attribute cannot
    be set, is left as it is."""
    try:
        own = getattr(state, "save_current_state", None)
        if not callable(own):
            return

        def save_current_state(*args: Any, **kwargs: Any) -> Any:
            bridge()
            return own(*args, **kwargs)

        state.save_current_state = save_current_state
    except KeyboardInterrupt:
        raise
    except BaseException:  # noqa: BLE001, S110 -- a slotted or odd object keeps its own method
        pass
