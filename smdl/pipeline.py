"""The validation pipeline for one spec: read -> parse -> schema -> model -> checks -> locate.

Every stage returns its result plus diagnostics; a stage that cannot go on stops this
file only. Positions are computed last, and only when there is something to report.
"""

from __future__ import annotations

from smdl import model, parse, read, schema


class FileResult:
    """What validation found in one file."""

    __slots__ = ("path", "diagnostics", "spec", "io_error", "text")

    def __init__(self, path, diagnostics, spec=None, io_error=False, text=""):
        self.path = path
        self.diagnostics = diagnostics
        self.spec = spec
        self.io_error = io_error
        self.text = text

    @property
    def errors(self) -> int:
        return sum(1 for d in self.diagnostics if d.severity == "error")

    @property
    def warnings(self) -> int:
        return sum(1 for d in self.diagnostics if d.severity == "warning")


def validate_path(path: str) -> FileResult:
    source, diagnostics, io_error = read.read_path(path)
    if source is None:
        return FileResult(path, diagnostics, io_error=io_error)
    return validate_text(source.text, path)


def validate_text(text: str, path: str = "<string>") -> FileResult:
    """Validate spec text; the result's diagnostics are located and sorted."""
    with _no_gc():
        document, diagnostics = parse.parse(text)
        spec = None
        if document is not None:
            spec, diagnostics = analyse(document)
    return FileResult(path, locate(diagnostics, text), spec, text=text)


class _no_gc:
    """Pause the cyclic garbage collector while a spec is parsed and analysed.

    A parsed spec is millions of small acyclic objects; the collector's repeated full
    passes over them made large specs superlinear (100,000 states: 2x slower).
    """

    def __enter__(self):
        import gc

        self.was_enabled = gc.isenabled()
        gc.disable()

    def __exit__(self, *exc):
        import gc

        if self.was_enabled:
            gc.enable()


def analyse(document):
    """Schema check, model and graph checks of a parsed document: ``(spec, diagnostics)``."""
    from smdl import checks

    diagnostics = schema.check(document)
    spec = model.build(document, diagnostics)
    diagnostics.extend(checks.run(spec))
    return spec, diagnostics


def locate(diagnostics, text: str) -> list:
    """Fill in the positions of ``diagnostics`` and drop those suppressed inline; sorted."""
    if not diagnostics:
        return []
    index = None
    located = []
    for diagnostic in diagnostics:
        if not diagnostic.located:
            if index is None:
                from smdl.index import build

                index = build(text)
            diagnostic = diagnostic.at(index.span(diagnostic.key, diagnostic.anchor))
        located.append(diagnostic)
    if "smdl:" in text:
        if index is None:
            from smdl.index import build

            index = build(text)
        located = [d for d in located if not _suppressed(d, index)]
    located.sort()
    return located


def _suppressed(diagnostic, index) -> bool:
    codes = index.suppressions(diagnostic.line)
    return "*" in codes or diagnostic.code in codes
