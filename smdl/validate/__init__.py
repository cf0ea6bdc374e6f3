"""The validation service: one way from a spec to its findings, its machine and its inputs.

Every command, ``smdl.load()``, the start-up fast path and an editor's language server
validate through :class:`Session`::

    session = Session()
    checked = session.validate(Source("site.toml"))              # a file, read once
    checked = session.validate(Source("site.toml", text=buffer))  # an unsaved buffer
    checked.usable, checked.spec, checked.digest, checked.inputs

A session lives as long as its caller wants: across the files of one ``smdl validate``
run each referenced file is read and reported once. What is decided here and nowhere
else: which files are inputs (:attr:`Checked.inputs`, so :meth:`Checked.clash` is the
one answer to "would this output overwrite an input?"), whether a result may be run,
generated or exported (:attr:`Checked.usable`), and the hash of the resolved machine
(:attr:`Checked.digest`, for the run store).
"""

from __future__ import annotations


class Source:
    """A spec to validate: ``path`` read once, or ``text`` (an unsaved buffer) named ``path``."""

    __slots__ = ("path", "text")

    def __init__(self, path: str, text: str | None = None):
        self.path = str(path)
        self.text = text

    def __repr__(self) -> str:
        return f"Source({self.path!r}{', text' if self.text is not None else ''})"


class Checked:
    """The outcome of validating one source.

    ``result`` is the spec's own :class:`smdl.language.result.FileResult` (located findings after
    the one suppression rule); ``others`` those of the files a composed spec references
    (each reported once per session); ``inputs`` every file the resolved machine was read
    from: the spec, its parent, each file it references (transitively), in that order.
    """

    __slots__ = ("result", "inputs", "texts", "parent")

    def __init__(self, result, inputs, texts, parent=None):
        self.result = result
        self.inputs = inputs
        self.texts = texts  # the text of each input as it was read, in the order of `inputs`
        self.parent = parent

    @property
    def path(self) -> str:
        return self.result.path

    @property
    def others(self) -> list:
        return self.result.others

    @property
    def results(self) -> list:
        """The spec's result, then those of the files it references."""
        return [self.result, *self.result.others]

    @property
    def spec(self):
        """The resolved, bound machine (None: it has errors, or the file is a library)."""
        return self.result.spec

    @property
    def errors(self) -> int:
        """Errors in the spec and in every file it references."""
        return sum(result.errors for result in self.results)

    @property
    def usable(self) -> bool:
        """Whether the machine may be run, generated or exported: no error in any file of it."""
        return self.spec is not None and self.errors == 0

    @property
    def digest(self) -> str:
        """A stable hash of the resolved machine: the same inputs give the same hash, a
        change in any of them another (file names are left out, so a moved project keeps it)."""
        import hashlib

        hasher = hashlib.sha256()
        for text in self.texts:
            data = text.encode("utf-8", errors="surrogatepass")
            hasher.update(len(data).to_bytes(8, "big"))
            hasher.update(data)
        return hasher.hexdigest()

    def clash(self, output: str) -> str | None:
        """The input that writing ``output`` would overwrite, or None (``-`` is stdout)."""
        return clash(output, self.inputs)


def clash(output: str | None, inputs) -> str | None:
    """The one rule for every output option of every command: the entry of ``inputs`` that
    writing ``output`` would overwrite (the same file by any name), or None; ``-`` is stdout."""
    if not output or output == "-":
        return None
    from smdl.fileio import same_file

    return same_file(output, [path for path in inputs if path])


class Session:
    """Validation of many sources in one process: each referenced file read once.

    ``source_roots`` (``--source``) adds the checks of the state classes the specs name;
    each module under them is parsed once per session.
    """

    def __init__(self, source_roots=(), references_within: str | None = None):
        self.source_roots = list(source_roots)
        self.references_within = references_within  # references may only name files below (None: the default)
        self._compose = None
        self._project: object = None  # the smdl.source.Project, made on first use
        self._flat: list = []  # (path, text) of the files validated before a spec composed
        self._reported: set = set()  # their real paths

    @property
    def compose(self):
        """The composition session (imported only when a spec composes)."""
        if self._compose is None:
            from smdl.compose import Session as ComposeSession

            self._compose = ComposeSession(self.references_within)
            for path, text in self._flat:
                self._compose.mark_reported(path, text)
            self._flat = []
        return self._compose

    def has_reported(self, path: str) -> bool:
        """Whether ``path`` was already reported in this session (as a spec or a referenced file)."""
        if _real(path) in self._reported:
            return True
        return self._compose is not None and self._compose.has_reported(path)

    def _mark_reported(self, path: str, text: str) -> None:
        """A file read from disk and reported: a later reference to it is not read or reported again."""
        self._reported.add(_real(path))
        if self._compose is not None:
            self._compose.mark_reported(path, text)
        else:
            self._flat.append((path, text))

    def validate(self, source: Source, parent: str | None = None, only_specs: bool = False):
        """Validate ``source`` (merged over the spec ``parent`` when given): a :class:`Checked`.

        With ``only_specs`` (a file found in a walk, ``--specs-only``) the answer is None
        for a file that is not a spec.
        """
        from smdl.validate import pipeline

        if parent is not None:
            from smdl.validate.parent import validate_file as over_parent

            result = over_parent(source.path, parent, source.text)
        elif source.text is None:
            result = pipeline.validate_file(source.path, only_specs, self)
        else:
            result = pipeline.validate_text(source.text, source.path, only_specs=only_specs, session=self)
        if result is None:
            return None
        if self.source_roots:
            self._add_source_findings(result)
        if source.text is None:
            self._mark_reported(result.path, result.text)
        inputs, texts = self._inputs(result, parent)
        return Checked(result, inputs, texts, parent)

    def _add_source_findings(self, result) -> None:
        from smdl.source.check import add_findings

        if self._project is None:
            from smdl.source import Project

            self._project = Project.reuse(self.source_roots)  # each module parsed once, and again only when changed
        add_findings(result, self._project, self._compose)

    def _inputs(self, result, parent):
        inputs, texts = [result.path], [result.text]
        if parent is not None:
            inputs.append(parent)
            texts.append(result.parent_text)
        if self._compose is not None:
            for path, text in self._compose.files_of(result.path):
                if path not in inputs:
                    inputs.append(path)
                    texts.append(text)
        for other in result.others:
            if other.path not in inputs:
                inputs.append(other.path)
                texts.append(other.text)
        return inputs, texts


def _real(path: str) -> str:
    import os

    try:
        return os.path.realpath(path)
    except (OSError, ValueError):
        return os.path.abspath(path)
