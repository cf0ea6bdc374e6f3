"""The error raised when a spec that has errors is loaded for running."""

from __future__ import annotations


class SpecError(Exception):
    """A spec with errors: it is never run. ``diagnostics`` holds every finding."""

    def __init__(self, path: str, diagnostics) -> None:
        self.path = path
        self.diagnostics = list(diagnostics)
        super().__init__(str(self))

    def __str__(self) -> str:
        lines = [f"{self.path} has errors and cannot be run:"]
        for d in self.diagnostics:
            message = d.message.replace("\n", "\\n")
            lines.append(f"{self.path}:{d.line}:{d.column}: {d.code} {message}")
        return "\n".join(lines)
