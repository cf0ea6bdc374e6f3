"""What a written value is: a parameter reference ``{ param = "N" }``, or a value of some kind.

Shared by the composition checks (:mod:`smdl.checks.composition`) and the binding of
parameters (:mod:`smdl.compose.tree`), so both read a reference the same way.
"""

from __future__ import annotations


def reference(value):
    """N when ``value`` is a parameter reference ``{ param = "N" }``, else None.

    The one definition of a reference: the binding below replaces exactly these
    (when N is bound), and the checks SM122/SM123 count exactly these.
    """
    if isinstance(value, dict) and len(value) == 1:
        parameter = value.get("param")
        if isinstance(parameter, str):
            return parameter
    return None


def kind_of(value) -> str:
    """What a value that is not a table is, in words: ``a string``, ``an integer`` ..."""
    return {bool: "a boolean", str: "a string", int: "an integer", float: "a float", list: "an array"}.get(type(value), "a value")
