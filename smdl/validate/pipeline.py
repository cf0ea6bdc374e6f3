"""The validation pipeline for one spec: read -> decode -> parse -> schema -> model -> checks -> locate.

Every stage returns its result plus diagnostics; a stage that cannot go on stops this
file only. The dialect (:mod:`smdl.language.dialects`, chosen by file name, TOML by default)
parses the text and, last, locates the findings that need a position and drops those
suppressed inline; everything in between reads the neutral document only.
"""

from __future__ import annotations

from smdl.language import model, read, schema
from smdl.language.dialects import choose
from smdl.language.result import FileResult, locate, no_gc, suppressed  # noqa: F401  (the pipeline's result, for its callers)


def validate_path(path: str, dialect=None) -> FileResult:
    """Read, decode and validate the file at ``path`` (its dialect chosen by its name)."""
    source, diagnostics, io_error = read.read_path(path)
    if source is None:
        return FileResult(path, diagnostics, io_error=io_error)
    return validate_text(source.text, path, dialect)


def validate_file(path: str, only_specs: bool = False, session=None):
    """Read and validate the file at ``path``; with ``only_specs`` None when it is not a spec.

    The bytes are read once; a file that cannot be decoded is still a result when it must
    be checked or when its text names a top-level key of the language (a broken spec).
    """
    from smdl.language.detect import mentions_spec_key

    data, diagnostics, io_error = read.read_bytes(path)
    if data is None:
        return FileResult(path, diagnostics, io_error=io_error)
    source, diagnostics = read.decode(path, data)
    if source is None:
        if not only_specs or mentions_spec_key(data.decode("utf-8", errors="replace")):
            return FileResult(path, diagnostics)
        return None
    return validate_text(source.text, path, only_specs=only_specs, session=session)


def validate_text(text: str, path: str = "<string>", dialect=None, only_specs: bool = False, session=None):
    """Validate spec text; the result's diagnostics are located and sorted.

    ``path`` names the text in reports and, unless ``dialect`` is given, chooses its dialect.
    With ``only_specs`` (files found in a directory, ``--specs-only``) the result is ``None``
    for a file that is not a spec: a document without any top-level key of the language, or
    rejected text in which no line starts with one (so a broken spec still fails).
    ``session`` (a :class:`smdl.validate.Session` or a composition session) shares the files
    a composed spec references across the files of one run.
    """
    from smdl.language.detect import mentions_spec_key

    dialect = choose(path, dialect)
    with no_gc():
        document, diagnostics = dialect.parse(text)
        if only_specs and not (dialect.is_spec(document) if document is not None else mentions_spec_key(text)):
            return None
        spec = None
        if document is not None and not diagnostics and dialect.composes and _composed(document):
            return composed(path, text, session)
        if document is not None and not dialect.composes:
            document, diagnostics = _standalone(document, diagnostics)
        if document is not None:
            spec, diagnostics = analyse(document, dialect, diagnostics)
    located = locate(diagnostics, text, dialect, document)
    return FileResult(path, located, spec, text=text, dialect=dialect, document=document)


def _standalone(document, diagnostics):
    """A spec of a dialect that does not compose, read on its own: its `remove` and `replace`
    marks resolved with no parent (SM115; composing dialects do this in :mod:`smdl.compose`)."""
    if not isinstance(document, dict):
        return document, diagnostics
    from smdl.language.inherit import standalone

    resolution = standalone(document)
    return resolution.document, diagnostics + resolution.diagnostics


def _composed(document) -> bool:
    from smdl.compose import uses_composition

    return uses_composition(document)


def composed(path: str, text: str, session=None) -> FileResult:
    """Validate a spec that uses composition: its result, ``others`` the referenced files' results."""
    session = getattr(session, "compose", session)
    if session is None:
        from smdl.compose import Session

        session = Session()
    root, others = session.validate(path, text)
    if root is None:  # reported earlier in this session: nothing new to say about it
        root = FileResult(path, [], text=text)
    root.others = others
    return root


def analyse(document, dialect=None, earlier=()):
    """Schema check, model and graph checks of a parsed document: ``(spec, diagnostics)``.

    ``earlier`` are the dialect's own findings about a document it could still read.
    """
    from smdl import checks

    dialect = choose("", dialect)
    words = dialect.words()
    diagnostics = list(earlier) + schema.check(document, words)
    if not dialect.composes:
        diagnostics.extend(schema.composition_keys(document, words))
    spec = model.build(document, diagnostics)
    diagnostics.extend(checks.run(spec))
    return spec, diagnostics
