"""Validate a spec file in any dialect, optionally over an externally given parent.

``--parent FILE`` (validate, run, render, generate, convert) reads the parent and the
child with their own dialects, merges them with :mod:`smdl.language.inherit`, and checks the
resolved machine. Findings are reported in the child's file: a finding about a part
the child did not write points at the nearest thing the child wrote and names the
parent's line as a related location.
"""

from __future__ import annotations

from smdl.language import inherit, read
from smdl.language.result import FileResult, suppressed
from smdl.rules.diagnostics import KEY


def dialect_for(path: str):
    """The dialect that reads ``path`` (by file name; TOML unless another claims it)."""
    from smdl.language.dialects import choose

    return choose(path)


class Source:
    """One file read and parsed: text, dialect, neutral document, parse findings."""

    def __init__(self, path, text, dialect, document, diagnostics):
        self.path, self.text, self.dialect = path, text, dialect
        self.document, self.diagnostics = document, diagnostics
        self._locator = None

    @property
    def locator(self):
        if self._locator is None:
            self._locator = self.dialect.locator(self.text, self.document)
        return self._locator


def load_source(path: str, text: str | None = None):
    """``(Source | None, FileResult | None)``: the parsed file, or the result that ends it."""
    if text is None:
        decoded, diagnostics, io_error = read.read_path(path)
        if decoded is None:
            return None, FileResult(path, diagnostics, io_error=io_error)
        text = decoded.text
    dialect = dialect_for(path)
    # A dialect's parse keeps `remove` entries: they are merged over the parent below.
    document, diagnostics = dialect.parse(text)
    source = Source(path, text, dialect, document, diagnostics)
    if document is None:
        return None, FileResult(path, locate(diagnostics, source.locator), text=text)
    return source, None


def validate_file(path: str, parent: str | None = None, text: str | None = None) -> FileResult:
    """Validate ``path`` (over ``parent`` when given); the result's diagnostics are located."""
    child, ended = load_source(path, text)
    if ended is not None:
        return ended
    if parent is None and child.dialect.composes and not child.diagnostics:
        from smdl.compose import uses_composition

        if uses_composition(child.document):
            from smdl.validate.pipeline import composed

            return composed(path, child.text)
    if parent is None:
        resolution = inherit.standalone(child.document)
        return _analyse(child, resolution, child.diagnostics)
    base, failed = load_source(parent)
    if failed is not None or base is None:
        return _parent_failed(child, parent, failed)
    base_resolution = inherit.standalone(base.document)
    own = _analyse(base, base_resolution, base.diagnostics)
    if own.errors:
        return _parent_failed(child, parent, None, own)
    mode = inherit.FIRST if child.dialect.name == "yaml" or base.dialect.name == "yaml" else inherit.MARKS
    resolution = inherit.merge(base_resolution.document, child.document, mode)
    result = _analyse(child, resolution, child.diagnostics, base)
    result.parent_text = base.text
    return result


def _parent_failed(child, parent, failed, own=None):
    """SM001 in the child that its parent cannot be used; the parent's own findings go with it
    as the result of the parent's file (``others``), so each names the file it is about."""
    from smdl.rules.gates import UNREADABLE

    detail = ""
    if failed is not None and failed.diagnostics:
        first = failed.diagnostics[0]
        detail = f": {first.message} (line {first.line})"
    message = f"Parent spec `{parent}` cannot be used{detail or ': it has errors of its own'}; run `smdl validate {parent}`"
    diagnostic = UNREADABLE(message, (), KEY, position=(1, 1, 1, 1))
    result = FileResult(child.path, [diagnostic], io_error=failed is not None and failed.io_error, text=child.text)
    parent_result = failed if failed is not None else own
    if parent_result is not None and parent_result.diagnostics:
        result.others = [parent_result]
    return result


def _analyse(source, resolution, parse_diagnostics, parent=None) -> FileResult:
    from smdl.language.result import no_gc
    from smdl.validate.pipeline import analyse

    with no_gc():
        spec, found = analyse(resolution.document, source.dialect, list(parse_diagnostics) + resolution.diagnostics)
        found = [d for d in found if not (d.code == "SM101" and d.key in resolution.dangling)]
    if parent is not None:
        found = [_place(d, source, parent, resolution) for d in found]
    return FileResult(source.path, locate(found, source.locator), spec, text=source.text, dialect=source.dialect, document=source.document)


def _place(diagnostic, child, parent, resolution):
    """A finding about what the parent wrote: at the child's nearest key, the parent's line related."""
    if diagnostic.located or _written_by_child(diagnostic.key, resolution):
        return diagnostic
    line, column, _, _ = parent.locator.span(diagnostic.key, diagnostic.anchor)
    related = ((parent.path, line, column, "written in the parent spec"),)
    if diagnostic.code == "SM117":
        target = diagnostic.subject[-1] if diagnostic.subject else ""
        remove = resolution.removed.get(target)
        if remove is not None:
            return diagnostic._replace(key=remove, anchor=KEY, related=related, fix=())
    return diagnostic._replace(related=diagnostic.related + related, fix=())  # what to fix is in the parent


def _written_by_child(key, resolution) -> bool:
    key = tuple(key)
    if key in resolution.from_child:
        return True
    # Names lists are unions: an entry is placed in the child's list when the child has one.
    return len(key) > 0 and key[0] in ("states", "outcomes") and key[:1] in resolution.from_child


def locate(diagnostics, locator) -> list:
    """Positions from ``locator`` for the diagnostics without one; suppressed ones dropped; sorted."""
    located = [d if d.located else d.at(locator.span(d.key, d.anchor)) for d in diagnostics]
    located = [d for d in located if not suppressed(d, locator)]
    located.sort()
    return located
