"""Stage 7: formatters, a registry of small functions over validation results.

Each formatter takes ``(results, summary, color)`` and returns the text to print;
even a file that could not be read goes through a formatter, so machine formats
always produce one valid document. Formatter modules load only when used.
"""

from __future__ import annotations

import os

FORMATTERS = {
    "text": "smdl.report.text:format_text",
    "json": "smdl.report.json_format:format_json",
    "sarif": "smdl.report.sarif:format_sarif",
    "github": "smdl.report.github:format_github",
}


def formatter(name: str):
    """The formatter function registered under ``name``."""
    import importlib

    module, _, attr = FORMATTERS[name].partition(":")
    return getattr(importlib.import_module(module), attr)


class Summary:
    """Totals over all files of one run."""

    __slots__ = ("checked", "skipped", "errors", "warnings", "files_with_problems")

    def __init__(self, results, skipped):
        self.checked = len(results)
        self.skipped = list(skipped)
        self.errors = sum(r.errors for r in results)
        self.warnings = sum(r.warnings for r in results)
        self.files_with_problems = sum(1 for r in results if r.diagnostics)

    def as_dict(self) -> dict:
        return {
            "files_checked": self.checked,
            "files_skipped": len(self.skipped),
            "skipped": [display_path(path) for path in self.skipped],
            "errors": self.errors,
            "warnings": self.warnings,
        }

    def sentence(self) -> str:
        """One line for humans, e.g. ``Found 2 errors and 1 warning in 1 of 3 files``."""
        checked = _plural(self.checked, "file")
        skipped = f" ({self.skipped_phrase()})" if self.skipped else ""
        if not self.errors and not self.warnings:
            return f"All checks passed: {checked} checked{skipped}"
        problems = " and ".join(p for p in (_plural(self.errors, "error", zero=False), _plural(self.warnings, "warning", zero=False)) if p)
        return f"Found {problems} in {self.files_with_problems} of {checked}{skipped}"


    def skipped_phrase(self) -> str:
        """``3 other files skipped``: files that are not specs (or not regular files)."""
        return f"{_plural(len(self.skipped), 'other file')} skipped"


def display_path(path: str) -> str:
    """A file name as every format shows it: valid UTF-8 text whatever the name's bytes.

    On POSIX a name that is not UTF-8 reaches Python with lone surrogates
    (surrogateescape); those bytes are shown as ``\\xNN`` so no output is invalid UTF-8.
    """
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        return path_bytes(path).decode("utf-8", errors="backslashreplace")
    return path


def path_bytes(path: str) -> bytes:
    """The bytes of a file name (what the file system holds), for percent-encoding and display."""
    try:
        return os.fsencode(path)
    except UnicodeEncodeError:  # a surrogate that did not come from the file system
        return path.encode("utf-8", errors="surrogatepass")


def _plural(n: int, word: str, zero: bool = True) -> str:
    if n == 0 and not zero:
        return ""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"


def ordered(results):
    """``(result, diagnostic)`` pairs sorted by path, line, column, code."""
    pairs = [(r.path, d, r) for r in results for d in r.diagnostics]
    pairs.sort(key=lambda item: (item[0], item[1].line, item[1].column, item[1].code))
    return [(r, d) for _, d, r in pairs]
