"""What validation says about one file, and the rules every path to it shares.

:class:`FileResult` is the result of one file (its findings, spec, text, dialect);
:func:`locate` gives findings their positions and applies the one suppression rule
(:func:`suppressed`); :class:`no_gc` pauses the collector while a spec is analysed.
The flat pipeline (:mod:`smdl.validate.pipeline`), ``--parent`` (:mod:`smdl.validate.parent`) and
composition (:mod:`smdl.compose`) all build their results here.
"""

from __future__ import annotations

import re

from smdl.language.dialects import choose

# The one grammar of an inline suppression, in every dialect: `smdl: ignore` (every code) or
# `smdl: ignore[SM106, SM107]`, anywhere in a comment; each dialect finds its comments.
_SUPPRESSION = re.compile(r"smdl:\s*ignore(?:\[([^\]]*)\])?")


def suppressed_codes(comment) -> frozenset:
    """The codes a comment's ``smdl: ignore[...]`` names; ``{"*"}`` for a bare ignore."""
    if not comment:
        return frozenset()
    match = _SUPPRESSION.search(comment)
    if not match:
        return frozenset()
    if match.group(1) is None:
        return frozenset({"*"})
    return frozenset(code.strip().upper() for code in match.group(1).split(",") if code.strip())


class FileResult:
    """What validation found in one file."""

    __slots__ = ("path", "diagnostics", "spec", "io_error", "text", "dialect", "document", "others", "parent_text")

    def __init__(self, path, diagnostics, spec=None, io_error=False, text="", dialect=None, document=None):
        self.others: list = []  # results of the files a composed spec references (smdl.compose)
        self.parent_text = ""  # the text of the `--parent` spec this file was merged over (smdl.validate.parent)
        self.path = path
        self.diagnostics = diagnostics
        self.spec = spec
        self.io_error = io_error
        self.text = text
        self.dialect = dialect  # the dialect that read `text` (None: nothing was parsed)
        self.document = document  # the neutral document, when the text parsed

    def add(self, found) -> None:
        """Add later findings (e.g. ``--source`` checks): located, suppressions applied, sorted."""
        if found:
            self.diagnostics = locate([*self.diagnostics, *found], self.text, self.dialect, self.document)

    @property
    def errors(self) -> int:
        return sum(1 for d in self.diagnostics if d.severity == "error")

    @property
    def warnings(self) -> int:
        return sum(1 for d in self.diagnostics if d.severity == "warning")


class no_gc:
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


def locate(diagnostics, text: str, dialect=None, document=None) -> list:
    """Fill in the positions of ``diagnostics`` and drop those suppressed inline; sorted.

    Suppressions are read only from text the dialect parsed (``document`` not None):
    comments cannot be told from strings in text the parser rejected.
    """
    if not diagnostics:
        return []
    locator = None
    located = []
    lines = None
    for diagnostic in diagnostics:
        if not diagnostic.located:
            if locator is None:
                locator = choose("", dialect).locator(text, document)
            diagnostic = diagnostic.at(locator.span(diagnostic.key, diagnostic.anchor))
        if diagnostic.fix and not diagnostic.fix.edits:
            from smdl.language import fixes  # only for a finding that has a fix

            if locator is None:
                locator = choose("", dialect).locator(text, document)
            lines = lines or fixes.Lines(text)
            diagnostic = fixes.resolve(diagnostic, locator, text, choose("", dialect).name, lines)
        located.append(diagnostic)
    if document is not None:
        if locator is None:
            locator = choose("", dialect).locator(text, document)
        located = [d for d in located if not suppressed(d, locator)]
    located.sort()
    return located


def suppressed(diagnostic, locator) -> bool:
    """Whether an inline comment silences ``diagnostic``; never a gate finding (SM001-SM099).

    Gate findings made later checks skip: silencing one would show a file that was never
    checked as clean (as ruff's ``noqa`` cannot hide a syntax error). The one suppression
    rule: every path to a result (a spec alone, over a ``--parent``, composed) applies it.
    """
    if diagnostic.code.startswith("SM0"):
        return False
    codes = locator.suppressions(diagnostic.line)
    return "*" in codes or diagnostic.code in codes
