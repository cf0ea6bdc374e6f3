"""What validate says about a legacy YAML spec until the YAML reader lands (issue 10).

One small function, to be replaced by the YAML dialect.
"""

from __future__ import annotations

from smdl.diagnostics import FILE
from smdl.read import UNREADABLE

YAML_SUFFIXES = (".yaml", ".yml")


def is_yaml_name(path: str) -> bool:
    return path.lower().endswith(YAML_SUFFIXES)


def not_read_yet(path: str):
    """A :class:`FileResult` with one SM001 finding that says how to go on."""
    from smdl.pipeline import FileResult

    message = (
        "The legacy YAML dialect (mas_execution_manager's list of state descriptions) is not read yet; "
        "rewrite the machine as a TOML spec (see docs/language.md) and validate that"
    )
    return FileResult(path, [UNREADABLE(message, anchor=FILE, position=(1, 1, 1, 1))])
