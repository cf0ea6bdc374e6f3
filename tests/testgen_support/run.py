"""Running generated suites: in a pytest subprocess, or test by test in this process."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys


def pytest_in(folder, *args, timeout=300):
    """Run pytest on ``folder`` in a subprocess: ``(exit code, output)``."""
    command = [sys.executable, "-m", "pytest", "-q", "-rfE", "-p", "no:cacheprovider", "--import-mode=importlib", *args, str(folder)]
    # A generated suite needs pytest alone, as in a user's project: the plugins of the test extras
    # (hypothesis, pytest-asyncio, pytest-lsp, playwright) took about 3 s of each run to load.
    env = {**os.environ, "PYTEST_DISABLE_PLUGIN_AUTOLOAD": "1"}
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=folder, check=False, env=env)
    return done.returncode, done.stdout + done.stderr


_SUMMARY = re.compile(r"(\d+) (passed|failed|skipped|errors?|xfailed)")


def counts(output: str) -> dict:
    """``{"passed": n, "failed": n, ...}`` from pytest's summary line (the last line that has
    counts: a plugin's warning on stderr may follow it)."""
    line = next((line for line in reversed(output.splitlines()) if _SUMMARY.search(line)), "")
    return {word: int(n) for n, word in _SUMMARY.findall(line)}


def import_module(path):
    loader = importlib.util.spec_from_file_location(f"generated_{abs(hash(str(path)))}", path)
    module = importlib.util.module_from_spec(loader)
    loader.loader.exec_module(module)
    return module


def taken_transitions(module_path, folder):
    """Call every test of a generated machine module here; the transitions its runs took."""
    module = import_module(module_path)
    machine = module._runtime(folder)
    taken = set()

    def recording(states, on_event):
        def both(event):
            if event["event"] == "transition" and event.get("target") is not None:
                taken.add((event["state"], event["outcome"], event["target"]))
            on_event(event)

        machine(states, both)

    recording.preempt = machine.preempt
    names = [name for name in dir(module) if name.startswith("test_")]
    for name in names:
        getattr(module, name)(recording)
    return taken, names
