"""Generating executors into a folder and importing them, for the tests."""

from __future__ import annotations

import importlib.util
import itertools
import sys

from smdl.generate.codegen.executor import generate_executor

_counter = itertools.count()


def import_file(path):
    """Import the module at ``path`` under a fresh name (executors never share state)."""
    name = f"_smdl_executor_{next(_counter)}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def build_executor(spec, folder, spec_name="spec.toml"):
    """Generate ``spec``'s executor in ``folder`` and import it."""
    path = folder / f"executor_{next(_counter)}.py"
    path.write_text(generate_executor(spec, spec_name), encoding="utf-8")
    return import_file(path)


VOLATILE = ("stamp", "run_id", "duration_s", "traceback")


def comparable(events):
    """Events without what differs between two runs of the same machine."""
    return [{k: v for k, v in e.items() if k not in VOLATILE} for e in events]
