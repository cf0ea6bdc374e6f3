"""References between machines (rule R1) and the files they name, each read once.

A reference string splits at its first `#`: ``"#N"`` is ``[machines.N]`` of the file
that writes it, ``"p.toml"`` the root machine of ``p.toml``, ``"p.toml#N"`` its
``[machines.N]``. Paths are relative to the directory of the referring file. A
:class:`Files` reads every file once per run, keyed by its real path, so a file that
changes while smdl runs is seen in one state only, and positions always come from the
text that was parsed. What cannot be loaded is a reason string, which the resolver
turns into SM113 at the reference.
"""

from __future__ import annotations

import os

from smdl.rules import define
from smdl.rules.diagnostics import ERROR, name
from smdl.rules.suggest import did_you_mean

UNRESOLVED = define(
    "SM113",
    "unresolved-reference",
    ERROR,
    "`extends` or `machine` reference cannot be resolved",
    """
    A reference names a machine smdl cannot load: the file is missing or unreadable,
    is a directory, is not TOML, is not a spec or a library of machines, or has no
    `[machines.NAME]` for `#NAME`. Paths are relative to the file that writes them.
    The state that uses the reference gets no other finding: fix the reference first.

    Bad:
        [state_descriptions.PICK]
        machine = "pick.toml#grasp_carefuly"
        transitions = { PICKED = "DONE", FAILED = "FAILED" }

    Good:
        [state_descriptions.PICK]
        machine = "pick.toml#grasp_carefully"
        transitions = { PICKED = "DONE", FAILED = "FAILED" }
    """,
)

CYCLE = define(
    "SM114",
    "reference-cycle",
    ERROR,
    "Reference cycle: a machine extends or contains itself",
    """
    A machine extends or contains itself, directly or through other machines and
    files, so it would be infinitely large. The message prints the chain of
    references; break it at the reference marked.

    Bad:
        [machines.search]
        states = ["LOOK"]
        outcomes = ["FOUND"]
        [machines.search.state_descriptions.LOOK]
        machine = "#search"
        initial_state = true
        transitions = { FOUND = "FOUND" }

    Good:
        [machines.search.state_descriptions.LOOK]
        state_module_name = "perception.look"
        state_class_name = "Look"
        initial_state = true
        transitions = { found = "FOUND" }
    """,
)

ROOT = "root"  # the body of a machine reference without `#NAME`


def split(reference: str):
    """``(path or "", name or None)`` of a reference string: ``"p.toml#N"`` -> ``("p.toml", "N")``."""
    path, hash_, machine = reference.partition("#")
    return path, (machine if hash_ else None)


class Loaded:
    """One file read and parsed for composition: its text, document and parse findings."""

    __slots__ = ("real", "path", "text", "dialect", "document", "diagnostics", "bodies", "order", "reason", "_locator")

    def __init__(self, real, path):
        self.real = real  # the real path: the key of the file in a run
        self.path = path  # how reports name it (relative to where the user started)
        self.text = ""
        self.dialect = None
        self.document = None  # None when it did not parse
        self.diagnostics: list = []  # findings in this file (located at the end)
        self.bodies: dict = {}  # body prefix (key path) -> Body, filled by smdl.compose.bodies
        self.order = 0  # load order in the run
        self.reason = ""  # why it cannot be referenced ("" when it can)
        self._locator = None

    @property
    def locator(self):
        if self._locator is None:
            self._locator = self.dialect.locator(self.text, self.document)
        return self._locator

    def __repr__(self) -> str:
        return f"Loaded({self.path!r})"


class Files:
    """Every file of one run, by real path: each is read and parsed once."""

    def __init__(self):
        self.by_real: dict = {}
        self.texts: dict = {}  # real path -> text already read in this run (by the flat pipeline)
        self.reals: dict = {}  # path as written -> its real path, resolved once in this run

    def real(self, path: str) -> str:
        """``_real(path)``, once per path in this run (100 files naming one parent resolve it once)."""
        found = self.reals.get(path)
        if found is None:
            found = self.reals[path] = _real(path)
        return found

    def remember(self, path: str, text: str) -> None:
        """A file this run has read already: a reference to it uses this text, not a second read."""
        real = self.real(path)
        if real not in self.by_real:
            self.texts[real] = text

    def load(self, path: str, text: str | None = None) -> Loaded:
        """The file at ``path`` (read unless ``text`` is given); never raises for bad input."""
        real = self.real(path)
        found = self.by_real.get(real)
        if found is not None:
            return found
        if text is None:
            text = self.texts.pop(real, None)
        loaded = Loaded(real, path)
        loaded.order = len(self.by_real)
        self.by_real[real] = loaded
        _read(loaded, text)
        return loaded

    def known(self, path: str):
        return self.by_real.get(self.real(path))


_MARKERS = (".git", "pyproject.toml")
_SHAPED = ("state_descriptions", "machines", "extends")  # what a referenced spec or library must have


class Within:
    """Where references may lead: under one folder (``--references-within``), else under the
    repository root of the referring file (the nearest folder upward holding ``.git`` or
    ``pyproject.toml``), else its own folder. A reference elsewhere is never read: a spec
    could otherwise make smdl read any file and quote it in a public CI log."""

    def __init__(self, folder: str | None = None, real=None):
        self._real = real or _real  # a run's cached resolution (Files.real)
        self.folder = self._real(folder) if folder else None
        self._roots: dict = {}  # real folder of a referring file -> its default root

    def refuses(self, referrer: str, target: str) -> str | None:
        """None when ``target`` may be read from ``referrer``; else the limit, for the message."""
        root = self.folder or self._default(os.path.dirname(self._real(referrer)))
        real = self._real(target)
        try:
            inside = os.path.commonpath([root, real]) == root
        except ValueError:  # another drive (Windows)
            inside = False
        if inside:
            return None
        if self.folder:
            return f"`{_shown(root)}` (--references-within)"
        return f"`{_shown(root)}`, the folder references must stay in (the repository root; choose another with --references-within DIR)"

    def _default(self, folder: str) -> str:
        found = self._roots.get(folder)
        if found is None:
            found = folder
            current = folder
            while True:
                if any(os.path.exists(os.path.join(current, marker)) for marker in _MARKERS):
                    found = current
                    break
                up = os.path.dirname(current)
                if up == current:
                    break
                current = up
            self._roots[folder] = found
        return found


def _shown(folder: str) -> str:
    """A folder as a message shows it: relative to the working directory when below it."""
    try:
        relative = os.path.relpath(folder)
    except ValueError:
        return folder
    return folder if relative.startswith("..") else relative


def _real(path: str) -> str:
    try:
        return os.path.realpath(path)
    except (OSError, ValueError):
        return os.path.abspath(path)


def _unreadable(message: str) -> str:
    """The reader's SM001 message as a reason for SM113: about the referenced file, with no
    advice to read standard input (a reference cannot name it)."""
    cause = message.removeprefix("Cannot read file: ").removesuffix(" (use - to read standard input)")
    return f"cannot be read: {cause}" if cause else "cannot be read"


def _read(loaded: Loaded, text):
    from smdl.language import read
    from smdl.language.dialects import choose, for_path
    from smdl.language.dialects.toml import TOML

    if text is None:
        if not os.path.lexists(loaded.path):
            loaded.reason = "does not exist"
            return
        if os.path.isdir(loaded.real):
            loaded.reason = "is a directory"
            return
        data, diagnostics, _ = read.read_bytes(loaded.path)
        if data is None:
            loaded.reason = _unreadable(diagnostics[0].message if diagnostics else "")
            loaded.diagnostics = diagnostics
            return
        source, diagnostics = read.decode(loaded.path, data)
        if source is None:
            loaded.reason = "is not UTF-8 text"
            loaded.diagnostics = diagnostics
            return
        text = source.text
    loaded.text = text
    claimed = for_path(loaded.path)
    loaded.dialect = choose(loaded.path) if claimed is None or claimed is TOML else claimed
    if loaded.dialect is not TOML:
        loaded.reason = f"is a {loaded.dialect.name.upper()} file; only TOML specs can be referenced"
        return
    document, diagnostics = TOML.parse(text)
    loaded.document = document
    loaded.diagnostics = list(diagnostics)
    if document is None:
        first = diagnostics[0]
        loaded.reason = f"is not valid TOML (line {first.line}: {first.message})"
    elif not any(key in document for key in _SHAPED):
        # Named, never quoted: its findings would echo the values of a file that is no spec
        # (a pyproject.toml, a secrets file) into the log.
        loaded.reason = "is neither a spec nor a library of machines (no `state_descriptions`, `machines` or `extends`)"
        loaded.diagnostics = []


def describe(reference: str, loaded: Loaded | None, machine: str | None) -> str:
    """Why a reference cannot be resolved, as a message (SM113)."""
    if loaded is not None and loaded.reason:
        return f"Reference {name(reference)} cannot be resolved: `{loaded.path}` {loaded.reason}"
    assert loaded is not None and loaded.document is not None
    machines = loaded.document.get("machines")
    names = list(machines) if isinstance(machines, dict) else []
    where = "this file" if not split(reference)[0] else f"`{loaded.path}`"
    return (
        f"Reference {name(reference)} cannot be resolved: {where} has no `[machines.{machine}]`"
        f"{did_you_mean(machine, names, 'machine')}"
    )


