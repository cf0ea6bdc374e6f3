"""Python blocks: run one after another in one interpreter per Markdown file, sharing their names.

A later block of a page may use what an earlier one defined (`machine` in docs/runtime.md), as a
reader who pastes them in order would. The interpreter runs in the sandbox with the sandbox first
on `sys.path`, like `python` started there; each block's printed output and traceback come back.
"""

from __future__ import annotations

import json
import subprocess
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

from docs_support.shell import TIMEOUT_S, environment

# Runs in the child: read one JSON request a line, run it in the shared namespace, answer one line.
_DRIVER = r"""
import contextlib, io, json, sys, traceback
sys.path[0] = ""
namespace = {"__name__": "__main__"}
answer = sys.stdout
for request in sys.stdin:
    request = json.loads(request)
    printed = io.StringIO()
    error = None
    with contextlib.redirect_stdout(printed), contextlib.redirect_stderr(printed):
        try:
            exec(compile(request["code"], request["name"], "exec"), namespace)
        except BaseException:
            error = traceback.format_exc()
    answer.write(json.dumps({"output": printed.getvalue(), "error": error}) + "\n")
    answer.flush()
"""


@dataclass(frozen=True)
class PythonRan:
    output: str
    error: str | None  # the traceback, when the block raised


class PythonSession:
    """One interpreter for the Python blocks of one Markdown file."""

    def __init__(self, cwd: Path) -> None:
        self._process = subprocess.Popen(
            [sys.executable, "-c", _DRIVER],
            cwd=cwd,
            env=environment(),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            encoding="utf-8",
        )

    def run(self, code: str, name: str) -> PythonRan:
        assert self._process.stdin and self._process.stdout
        if self._process.poll() is not None:
            return PythonRan("", f"the interpreter of this page exited (code {self._process.returncode}) before this block")
        self._process.stdin.write(json.dumps({"code": code, "name": name}) + "\n")
        self._process.stdin.flush()
        answers: list[str] = []
        reader = threading.Thread(target=lambda: answers.append(self._process.stdout.readline()), daemon=True)
        reader.start()
        reader.join(TIMEOUT_S)
        if reader.is_alive():
            self._process.kill()
            return PythonRan("", f"the block did not finish within {TIMEOUT_S} s")
        line = answers[0] if answers else ""
        if not line:
            self._process.wait(timeout=TIMEOUT_S)
            return PythonRan("", f"the interpreter exited (code {self._process.returncode}) while running this block")
        answer = json.loads(line)
        return PythonRan(answer["output"], answer["error"])

    def close(self) -> None:
        if self._process.poll() is None:
            assert self._process.stdin
            self._process.stdin.close()
            try:
                self._process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
