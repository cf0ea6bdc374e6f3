"""Shell blocks: the commands in them, the install steps left out, and running them in a sandbox.

A ```console block holds commands after `$ ` prompts, each followed by the output it shows; a
```sh, ```bash or ```shell block holds commands only. Install steps (creating or activating a
virtual environment, `pip install`, `python -m pip`, `apt-get`, `brew`, `dnf`, `winget`) are not run:
the test runs with smdl already installed, the way .ci/run installs it. A command line
`A && B && C` loses only the segments that are install steps.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import uuid
from dataclasses import dataclass
from pathlib import Path

TIMEOUT_S = 300
NESTED = "SMDL_INSIDE_DOC_TEST"

_INSTALL = re.compile(
    r"""^(sudo\s+)?(
        pip3?\s |
        python3?\s+-m\s+(pip|venv)\s |
        (\.|source)\s+\S*activate\s*$ |
        (apt-get|apt|brew|dnf|winget)\s
    )""",
    re.VERBOSE,
)


@dataclass(frozen=True)
class Command:
    text: str  # what runs, install steps removed ("" when nothing is left)
    dropped: tuple[str, ...]  # the install steps left out
    shown: str  # the output the doc shows after it (console blocks), else ""
    line: int  # 1-based line in the Markdown file


def without_install_steps(command: str) -> tuple[str, tuple[str, ...]]:
    """`command` with its `&&`-separated install steps removed, and the steps removed."""
    kept, dropped = [], []
    for segment in (s.strip() for s in command.split("&&")):
        (dropped if _INSTALL.match(segment + " ") else kept).append(segment)
    return " && ".join(kept), tuple(dropped)


def console_commands(text: str, first_line: int) -> list[Command]:
    """The `$ ` commands of a console block, continuation lines joined, each with the output shown."""
    commands: list[Command] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            if lines[i].strip():
                raise ValueError(f"line {first_line + i}: output before the first `$ ` command")
            i += 1
            continue
        start = i
        parts = [lines[i][2:]]
        while parts[-1].endswith("\\") and i + 1 < len(lines):
            i += 1
            parts.append(lines[i].removeprefix("> "))
        i += 1
        shown = []
        while i < len(lines) and not lines[i].startswith("$ "):
            shown.append(lines[i])
            i += 1
        runnable, dropped = without_install_steps("\n".join(parts))
        commands.append(Command(runnable, dropped, "\n".join(shown), first_line + start))
    return commands


def script_commands(text: str, first_line: int) -> list[Command]:
    """The commands of a sh/bash/shell block: one a logical line (a trailing `\\` continues it)."""
    commands: list[Command] = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        start = i
        parts = [lines[i]]
        while parts[-1].endswith("\\") and i + 1 < len(lines):
            i += 1
            parts.append(lines[i])
        i += 1
        joined = "\n".join(parts)
        if not joined.strip() or joined.lstrip().startswith("#"):
            continue
        runnable, dropped = without_install_steps(joined)
        commands.append(Command(runnable, dropped, "", first_line + start))
    return commands


def environment() -> dict[str, str]:
    """The environment commands run in: this interpreter's scripts (smdl, pytest) first on PATH."""
    env = dict(os.environ)
    scripts = str(Path(sys.executable).parent)
    env["PATH"] = scripts + os.pathsep + env.get("PATH", "")
    env["PYTHONUNBUFFERED"] = "1"  # stdout and stderr interleave as they do on a terminal
    env.pop("PYTHONPATH", None)
    env[NESTED] = "1"  # a doc that runs the test suite must not run the doc tests again, and so on
    return env


@dataclass(frozen=True)
class Ran:
    outputs: tuple[str, ...]  # what each command printed, stdout and stderr together
    returncode: int


def run_commands(commands: list[Command], cwd: Path, stop_on_error: bool) -> Ran:
    """Run the commands in one bash process (so `cd` and variables carry over), output split per command."""
    marker = f"--doc-test-{uuid.uuid4().hex}--"
    script = ["exec 2>&1"]
    if stop_on_error:
        script.append("set -e")
    for command in commands:
        script.append(f"printf '\\n%s\\n' '{marker}'")
        script.append(command.text or ":")
    try:
        done = subprocess.run(
            ["bash", "-c", "\n".join(script)],
            cwd=cwd,
            env=environment(),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            timeout=TIMEOUT_S,
        )
    except subprocess.TimeoutExpired as timeout:
        out = (timeout.stdout or b"").decode("utf-8", "replace")
        return Ran((f"{out}\n(timed out after {TIMEOUT_S} s)",), -1)
    text = done.stdout.decode("utf-8", "replace")
    pieces = text.split(f"\n{marker}\n")
    return Ran(tuple(pieces[1:]) if len(pieces) > 1 else (text,), done.returncode)
