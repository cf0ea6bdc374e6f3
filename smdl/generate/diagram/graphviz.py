"""Running the Graphviz ``dot`` program, with a clear message when it is missing."""

from __future__ import annotations

import re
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
    return normalise_pdf(done.stdout) if fmt == "pdf" else done.stdout


# cairo (1.16, as Graphviz uses it) stamps each PDF with the time it was written and does not
# honour SOURCE_DATE_EPOCH, so two renders a second apart differ and `--check` sees drift.
_PDF_DATE = re.compile(rb"(/(?:CreationDate|ModDate)\s*\(D:)(\d{4,14})")


def normalise_pdf(data: bytes) -> bytes:
    """``data`` with its creation and modification dates set to 1970-01-01 (same length).

    Only digits are replaced, one for one, so the byte offsets of the PDF's
    cross-reference table stay right and the file stays valid.
    """
    return _PDF_DATE.sub(lambda m: m[1] + b"19700101000000"[: len(m[2])].ljust(len(m[2]), b"0"), data)
