"""What a run works on and what it gives back: the table, the blackboard, the result.

Standard library only and no smdl imports except other embedded runtime modules:
``smdl generate executor`` embeds this module (see ``smdl/generate/codegen/embed.py``).
"""

import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from types import MethodType
from typing import Any

FINISHED = "FINISHED"
FAILED = "FAILED"
PREEMPTED = "PREEMPTED"
ERROR = "ERROR"

# state name -> (module, class, constructor arguments)
Plan = Mapping[str, tuple[str, str, Mapping[str, Any]]]


class _Method:
    """A method of :class:`Userdata` that an entry of the same name cannot hide.

    A data descriptor wins over the instance's ``__dict__`` (where the entries live), so
    ``ud.keys()`` stays the method even when userdata holds an entry ``keys``; that entry is
    an item (``ud["keys"]``), and ``ud.keys = value`` sets the item.
    """

    __slots__ = ("function", "name")

    def __init__(self, function: Callable[..., Any]) -> None:
        self.function = function
        self.name = function.__name__

    def __get__(self, instance: Any, owner: Any = None) -> Any:
        return self.function if instance is None else MethodType(self.function, instance)

    def __set__(self, instance: Any, value: Any) -> None:
        instance.__dict__[self.name] = value

    def __delete__(self, instance: Any) -> None:
        try:
            del instance.__dict__[self.name]
        except KeyError:
            raise AttributeError(self.name) from None


class Userdata:
    """The blackboard the states of one run share: ``ud.key`` and ``ud["key"]`` are one entry.

    ``get``, ``keys`` and ``as_dict`` are always the methods: an entry with one of those
    names is an item only (see :class:`_Method`).
    """

    def __init__(self, initial: Mapping[str, Any] | None = None, **entries: Any) -> None:
        if initial:
            self.__dict__.update(initial)
        self.__dict__.update(entries)

    def __getattr__(self, name: str) -> Any:
        # Only reached for a missing entry; declared so type checkers accept ``ud.anything``.
        raise AttributeError(f"userdata has no entry {name!r}")

    def __getitem__(self, key: str) -> Any:
        try:
            return self.__dict__[key]
        except KeyError:
            raise KeyError(key) from None

    def __setitem__(self, key: str, value: Any) -> None:
        self.__dict__[key] = value

    def __delitem__(self, key: str) -> None:
        del self.__dict__[key]

    def __contains__(self, key: object) -> bool:
        return key in self.__dict__

    def __iter__(self) -> Any:
        return iter(list(self.__dict__))

    def __len__(self) -> int:
        return len(self.__dict__)

    @_Method
    def get(self, key: str, default: Any = None) -> Any:
        return self.__dict__.get(key, default)

    @_Method
    def keys(self) -> list[str]:
        """The entries' names, as SMACH's ``userdata.keys()`` gives them."""
        return list(self.__dict__)

    @_Method
    def as_dict(self) -> dict[str, Any]:
        """A shallow copy of every entry (what the ``finished`` event reports)."""
        return dict(self.__dict__)

    def __repr__(self) -> str:
        return f"Userdata({self.__dict__!r})"


class Result:
    """How a run ended: ``result`` is FINISHED, FAILED, PREEMPTED or ERROR."""

    __slots__ = ("duration_s", "message", "outcome", "result", "run_id", "trace", "userdata")

    def __init__(
        self,
        outcome: str | None,
        result: str,
        trace: list[str],
        duration_s: float,
        message: str | None = None,
        userdata: Userdata | None = None,
        run_id: str = "",
    ) -> None:
        self.outcome = outcome
        self.result = result
        self.trace = trace
        self.duration_s = duration_s
        self.message = message
        self.userdata = userdata if userdata is not None else Userdata()
        self.run_id = run_id

    @property
    def success(self) -> bool:
        return self.result == FINISHED

    def __repr__(self) -> str:
        # Result first and the message always shown: an ERROR must not pass unnoticed. No
        # duration or id, so that printing a result gives the same text on every run.
        return (
            f"Result(result={self.result!r}, outcome={self.outcome!r}, message={self.message!r}, "
            f"states={len(self.trace)})"
        )


class Table:
    """A machine as the engine sees it: names, transitions and how to build each state."""

    __slots__ = ("_protos", "initial", "outcomes", "plan", "sm_id", "success", "transitions")

    def __init__(
        self,
        sm_id: str,
        initial: str,
        outcomes: Sequence[str],
        transitions: Mapping[str, Mapping[str, str]],
        plan: Plan,
        success: Sequence[str],
    ) -> None:
        self.sm_id = sm_id
        self.initial = initial
        self.outcomes = tuple(outcomes)
        self.transitions = transitions
        self.plan = plan
        self.success = tuple(success)
        self._protos: dict[str, dict[str, dict[str, Any]]] | None = None

    def structure(self) -> list[dict[str, str]]:
        """Every transition as ``{source, target, name}``, in document order."""
        return [
            {"source": source, "target": target, "name": outcome}
            for source, row in self.transitions.items()
            for outcome, target in row.items()
        ]

    def transition_events(self) -> dict[str, dict[str, dict[str, Any]]]:
        """For each state and outcome, the ``transition`` event with its fixed fields filled in.

        The run loop copies one per step and sets ``seq``, ``stamp`` and ``duration_s``:
        copying a prepared dict costs about half of building one, and the step event is
        what the speed of a watched run depends on. Built once per table.
        """
        if self._protos is None:
            self._protos = {
                state: {
                    outcome: {
                        "event": "transition", "seq": 0, "stamp": 0.0, "state": state,
                        "outcome": outcome, "target": target, "duration_s": 0.0,
                    }
                    for outcome, target in row.items()
                }
                for state, row in self.transitions.items()
            }
        return self._protos

    def with_arguments(self, overrides: Mapping[str, Mapping[str, Any]]) -> "Table":
        """A copy whose states get ``overrides[state]`` on top of their arguments."""
        plan = {}
        for name, (module, class_name, arguments) in self.plan.items():
            merged = dict(arguments)
            merged.update(overrides.get(name, {}))
            plan[name] = (module, class_name, merged)
        return Table(self.sm_id, self.initial, self.outcomes, self.transitions, plan, self.success)


PREEMPT_WAIT_S = 1.0  # how long a request waits for a state's request_preempt() to return


def ask_to_stop(state: Any, wait_s: float = PREEMPT_WAIT_S) -> None:
    """``state.request_preempt()``, if it has one, waited for at most ``wait_s`` seconds.

    It runs in a helper thread (a daemon), so a ``request_preempt()`` that blocks cannot hold
    up the run, the concurrence that asks it or the signal handler that asked for preemption;
    one that raises is ignored (the run is preempted all the same). A quick one has returned
    when this returns.
    """
    try:
        call = getattr(state, "request_preempt", None)
    except Exception:  # noqa: BLE001 -- a hostile __getattr__: nothing to ask
        return
    if not callable(call):
        return
    helper = threading.Thread(target=_quietly, args=(call,), name="smdl request_preempt", daemon=True)
    helper.start()
    helper.join(wait_s)


def _quietly(call: Callable[[], Any]) -> None:
    try:
        call()
    except Exception:  # noqa: BLE001, S110 -- a state's preemption hook cannot stop the run's own
        pass


class Preemption:
    """Thread-safe preemption requests for the runs of one machine.

    A request sets a flag the run loop reads between states and asks the running
    state to stop (its ``request_preempt()``). A request made while no run is going
    on applies to the next run. The flag is cleared when a run ends.
    """

    __slots__ = ("requested", "running")

    def __init__(self) -> None:
        self.requested = False
        self.running: tuple[list[str], dict[str, Any]] | None = None

    def request(self) -> None:
        self.requested = True
        running = self.running
        if running is None:
            return
        trace, instances = running
        if trace:
            ask_to_stop(instances.get(trace[-1]))  # the flag is set: the run ends PREEMPTED whatever it does


class Settings:
    """How a run treats the teams' existing classes (see docs/runtime.md).

    ``context``: the user's run-context entries (constructor parameters filled by name).
    ``construct``: ``lazy`` (each state on first entry) or ``eager`` (all before the
    first runs). ``preempt``: ``end`` (a preempted run ends PREEMPTED) or ``follow`` (the
    preempted state's outcome is followed through the transitions, as SMACH does).
    ``check_keys``: hold states that declare userdata keys to them. ``save_state``: set by a run
    that keeps checkpoints (``smdl run --store``), called when a state saves its state the
    mas way (``save_current_state()``); None otherwise.
    """

    __slots__ = ("check_keys", "construct", "context", "preempt", "save_state")

    CONSTRUCT = ("lazy", "eager")
    PREEMPT = ("end", "follow")

    def __init__(
        self,
        context: Mapping[str, Any] | None = None,
        construct: str = "lazy",
        preempt: str = "end",
        check_keys: bool = True,
    ) -> None:
        for option, value, allowed in (("construct", construct, self.CONSTRUCT), ("preempt", preempt, self.PREEMPT)):
            if value not in allowed:
                choices = " or ".join(f"`{name}`" for name in allowed)
                raise ValueError(f"{option} must be {choices}, not {value!r}")
        self.context = dict(context or {})
        self.construct = construct
        self.preempt = preempt
        self.check_keys = bool(check_keys)
        self.save_state: Callable[[], Any] | None = None


def check_success(success: Iterable[str], outcomes: Sequence[str]) -> tuple[str, ...]:
    """The success outcomes as a tuple; raises ValueError for one that is not declared."""
    chosen = tuple(success)
    unknown = [name for name in chosen if name not in outcomes]
    if unknown:
        declared = ", ".join(f"`{name}`" for name in outcomes) or "none"
        raise ValueError(f"success outcome `{unknown[0]}` is not declared (declared outcomes: {declared})")
    return chosen
