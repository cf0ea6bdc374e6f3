"""smdl: compiler and static validator for TOML state machine specifications.

The package root stays cheap to import (a cold ``smdl validate`` is measured
against ``python -c pass``); the runtime API is loaded on first use.
"""

__version__ = "0.1.0"

_LAZY = {
    "load": "smdl.runtime",
    "loads": "smdl.runtime",
    "Machine": "smdl.runtime",
    "Result": "smdl.runtime",
    "State": "smdl.runtime",
    "SpecError": "smdl.runtime",
}

__all__ = ["Machine", "Result", "SpecError", "State", "__version__", "load", "loads"]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'smdl' has no attribute {name!r}")
    import importlib

    return getattr(importlib.import_module(module), name)
