"""Describing values and exceptions of user code without ever raising.

A state may return or raise objects whose ``__str__``, ``__repr__`` or ``__hash__`` raise;
the run must still end with a message naming what happened. Standard library only:
generated executors embed this module.
"""


def safe_repr(value: object) -> str:
    """``repr(value)``, or a description of the value when its ``__repr__`` raises."""
    try:
        return repr(value)
    except Exception as exc:  # noqa: BLE001 -- hostile user objects are described, not trusted
        return f"<{type(value).__name__} object whose repr raised {type(exc).__name__}>"


def safe_str(value: object) -> str:
    """``str(value)``, falling back to :func:`safe_repr` when ``__str__`` raises."""
    if type(value) is str:
        return value
    try:
        return str(value)
    except Exception:  # noqa: BLE001 -- see safe_repr
        return safe_repr(value)


def describe(exc: BaseException) -> str:
    """``Type: message`` (just ``Type`` when the message is empty) for an exception."""
    name = type(exc).__name__
    text = safe_str(exc)
    return f"{name}: {text}" if text else name


def plain_outcome(value: object) -> str | None:
    """A returned outcome as a plain ``str`` (a str subclass is copied), else None."""
    if type(value) is str:
        return value
    if isinstance(value, str):
        return str.__str__(value)
    return None
