"""Userdata as a SMACH state sees it: only the keys it declares.

A state object that declares its keys (SMACH's ``get_registered_input_keys()`` and
``get_registered_output_keys()``) gets a view of the blackboard: reading a key it does
not declare as input is an error naming the state and the key; writing a key it does
not declare as output is dropped, so no other state sees it (as SMACH does). Standard
library only: generated executors embed this module.
"""

from collections.abc import Callable
from typing import Any


class UndeclaredKeyError(LookupError):
    """A state read a userdata key it does not declare as input."""


def declared_keys(state: Any) -> tuple[frozenset, frozenset] | None:
    """(input keys, output keys) when ``state`` declares them, else None."""
    inputs = getattr(state, "get_registered_input_keys", None)
    outputs = getattr(state, "get_registered_output_keys", None)
    if not callable(inputs) and not callable(outputs):
        return None
    return (
        frozenset(inputs()) if callable(inputs) else frozenset(),
        frozenset(outputs()) if callable(outputs) else frozenset(),
    )


class KeyedView:
    """The blackboard through one state's declared keys."""

    __slots__ = ("_board", "_inputs", "_on_dropped", "_outputs", "_state")

    def __init__(
        self,
        board: Any,
        state: str,
        inputs: frozenset,
        outputs: frozenset,
        on_dropped: Callable[[str, str], Any] | None = None,
    ) -> None:
        object.__setattr__(self, "_board", board)
        object.__setattr__(self, "_state", state)
        object.__setattr__(self, "_inputs", inputs)
        object.__setattr__(self, "_outputs", outputs)
        object.__setattr__(self, "_on_dropped", on_dropped)

    def _check(self, key: str) -> None:
        if key not in self._inputs:
            declared = ", ".join(f"`{name}`" for name in sorted(self._inputs)) or "none"
            raise UndeclaredKeyError(
                f"state `{self._state}` read userdata key `{key}`, which it does not declare "
                f"as an input key (its input keys: {declared})"
            )

    def __getattr__(self, key: str) -> Any:
        if key.startswith("__"):
            raise AttributeError(key)
        self._check(key)
        return getattr(self._board, key)

    def __getitem__(self, key: str) -> Any:
        self._check(key)
        return self._board[key]

    def get(self, key: str, default: Any = None) -> Any:
        self._check(key)
        return self._board.get(key, default)

    def __setattr__(self, key: str, value: Any) -> None:
        self[key] = value

    def __setitem__(self, key: str, value: Any) -> None:
        if key not in self._outputs:
            if self._on_dropped is not None:
                self._on_dropped(self._state, key)
            return
        self._board[key] = value

    def __contains__(self, key: object) -> bool:
        return key in self._inputs and key in self._board

    def keys(self) -> list[str]:
        return [key for key in self._board if key in self._inputs]

    def __iter__(self) -> Any:
        return iter(self.keys())

    def __len__(self) -> int:
        return len(self.keys())

    def __repr__(self) -> str:
        return f"KeyedView({self._state!r}, inputs={sorted(self._inputs)}, outputs={sorted(self._outputs)})"
