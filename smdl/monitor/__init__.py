"""``smdl monitor``: the HTTP API, server-sent events and pages over a run store.

The server (:mod:`smdl.monitor.app`) needs the ``monitor`` extra (starlette, uvicorn);
:mod:`smdl.monitor.options`, :mod:`smdl.monitor.hub` and :mod:`smdl.monitor.watch` are
standard library only. No other command imports this package.
"""

from __future__ import annotations

import importlib

NEEDS = ("starlette", "uvicorn")
INSTALL = "pip install 'smdl-robot[monitor]'"


def missing() -> list[str]:
    """The monitor's libraries that cannot be imported (empty when it can run)."""
    absent = []
    for name in NEEDS:
        try:
            importlib.import_module(name)
        except ImportError:
            absent.append(name)
    return absent
