"""The error raised when a spec that has errors is loaded for running."""

from __future__ import annotations


class SpecError(Exception):
    """A spec with errors: it is never run. ``diagnostics`` holds every finding; ``files`` the
    file of each (the spec's own path when not given: a referenced file's finding names it)."""

    def __init__(self, path: str, diagnostics, files=None) -> None:
        self.path = path
        self.diagnostics = list(diagnostics)
        self.files = list(files) if files is not None else [path] * len(self.diagnostics)
        super().__init__(str(self))

    def __str__(self) -> str:
        lines = [f"{self.path} has errors and cannot be run:"]
        for d, where in zip(self.diagnostics, self.files, strict=False):
            message = d.message.replace("\n", "\\n")
            lines.append(f"{where}:{d.line}:{d.column}: {d.code} {message}")
        return "\n".join(lines)
