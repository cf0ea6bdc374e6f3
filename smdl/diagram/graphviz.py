"""Running the Graphviz ``dot`` program, with a clear message when it is missing."""

from __future__ import annotations

import shutil
import subprocess

INSTALL_HINT = (
    "install Graphviz (Debian/Ubuntu: `sudo apt-get install graphviz`, Fedora: `sudo dnf install graphviz`, "
    "macOS: `brew install graphviz`, Windows: `winget install graphviz`), "
    "or write DOT or Mermaid text instead (`--format dot` or `--format mermaid`)"
)


class GraphvizError(Exception):
    """`dot` is missing or failed; the message says what to do."""


def find_dot():
    """The path of the `dot` program on PATH, or None."""
    return shutil.which("dot")


def run_dot(dot_text: str, fmt: str) -> bytes:
    """Lay out ``dot_text`` and return the ``fmt`` (svg, png, pdf) file's bytes."""
    program = find_dot()
    if program is None:
        raise GraphvizError(f"the Graphviz `dot` program is needed for {fmt} output but was not found on PATH; {INSTALL_HINT}")
    try:
        done = subprocess.run([program, f"-T{fmt}"], input=dot_text.encode("utf-8"), capture_output=True, timeout=300, check=False)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise GraphvizError(f"running `{program}` failed: {error}") from None
    if done.returncode != 0:
        detail = done.stderr.decode("utf-8", "replace").strip()
        raise GraphvizError(f"`dot -T{fmt}` failed (exit {done.returncode}): {detail}")
    return done.stdout
