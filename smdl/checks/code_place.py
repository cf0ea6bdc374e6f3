"""Where a ``--source`` finding goes: the file and key that declare what it is about.

The checks see one use of a machine at a time, with keys relative to its body. Here
each finding is moved to the body that wrote the key (a part inherited through
`extends` goes to the parent that wrote it, with the child named as a related
location), and findings are merged per declaration: a machine used several times
gets one finding per problem. When only some uses have the problem (their bindings,
or the userdata written before them, differ), the message names those uses; every
use of a nested machine is a related location. One :class:`Reports` serves a whole
run, so a file used by several specs is told each thing once.
"""

from __future__ import annotations

from smdl.diagnostics import VALUE

_SHOWN = 6  # uses named in a message or as related locations


class Reports:
    """The source findings of one run: file results by real path, what was said already."""

    def __init__(self):
        self.results: dict = {}  # real path -> its FileResult in this run
        self.said: dict = {}  # real path -> {(key, code, message)} already added to that result

    def register(self, result) -> None:
        """The results of one validated spec: a file validated again gets a fresh record."""
        for each in (result, *result.others):
            real = _real(each.path)
            if self.results.get(real) is not each:
                self.results[real] = each
                self.said[real] = set()


class _Finding:
    __slots__ = ("diagnostic", "file", "uses", "scopes", "extra")

    def __init__(self, diagnostic, file):
        self.diagnostic = diagnostic
        self.file = file  # real path of the file it goes into
        self.uses: list = []  # the scopes in which it was found, in tree order
        self.scopes = 0  # how many uses the bodies it was found in have
        self.extra: list = []  # related locations added here (inherited by, used as)


def merge(reports: Reports, root_result, found_by_scope) -> dict:
    """``{real path: [diagnostics]}`` to add, one per declaration, for ``[(scope, diagnostics)]``."""
    uses_of_body: dict = {}
    for scope, _ in found_by_scope:
        uses_of_body[id(scope.body)] = uses_of_body.get(id(scope.body), 0) + 1
    root = _real(root_result.path)
    merged: dict = {}
    for scope, diagnostics in found_by_scope:
        for diagnostic in diagnostics:
            owner, key, inherited = _owner(scope.body, tuple(diagnostic.key))
            real = owner.file.real if owner is not None else root
            full = (owner.prefix if owner is not None else ()) + key
            ident = (real, full, diagnostic.code, diagnostic.message)
            finding = merged.get(ident)
            if finding is None:
                finding = merged[ident] = _Finding(diagnostic._replace(key=full), real)
                if inherited:
                    finding.extra.append(_here(scope.body, ("extends",), f"inherited by `{scope.body.label}`"))
            if scope not in finding.uses:
                finding.uses.append(scope)
    out: dict = {}
    for ident, finding in merged.items():
        said = reports.said.setdefault(finding.file, set())
        if ident[1:] in said:
            continue
        said.add(ident[1:])
        total = sum(uses_of_body[b] for b in {id(s.body) for s in finding.uses})
        out.setdefault(finding.file, []).append(_final(finding, total))
    return out


def _final(finding, total):
    """The diagnostic with the uses it was found in: named when not all, as related locations when nested."""
    diagnostic = finding.diagnostic
    nested = [s for s in finding.uses if s.machine.path]
    message = diagnostic.message
    if nested and len(finding.uses) < total:
        names = [f"`{_path(s)}`" for s in nested[:_SHOWN]] + (["…"] if len(nested) > _SHOWN else [])
        message += f" (when used as {', '.join(names)}; its other uses are fine)"
    related = list(diagnostic.related) + finding.extra
    sites = [s for s in nested if s.site is not None]
    for scope in sites[:_SHOWN]:
        body, key = scope.site
        related.append(_at(body, key, f"used as `{_path(scope)}` here"))
    return diagnostic._replace(message=message, related=tuple(related))


def _path(scope) -> str:
    return "/".join(scope.machine.path)


def _at(body, key, message):
    """A related location at ``key`` of ``body`` (through `extends`, where the key was written)."""
    owner, own, _ = _owner(body, tuple(key))
    owner = owner or body
    line, column, _, _ = owner.file.locator.span(owner.prefix + own, VALUE)
    return (owner.file.path, line, column, message)


def _here(body, key, message):
    """A related location at ``key`` as ``body`` itself writes it."""
    line, column, _, _ = body.file.locator.span(body.prefix + tuple(key), VALUE)
    return (body.file.path, line, column, message)


def _owner(body, key):
    """``(body that wrote key, key relative to it, whether it was inherited)``; ``(None, key, False)`` without a body."""
    if body is None:
        return None, key, False
    current = body
    while current.extends is not None and current.resolution is not None and not _written(current, key):
        parent = current.extends.target
        if parent is None or parent.resolution is None:
            break
        current = parent
    return current, key, current is not body


def _written(body, key) -> bool:
    """Whether the child ``body`` wrote ``key`` (or a value holding it) itself.

    A state table and its ``transitions`` and ``arguments`` are merged key by key, so
    writing part of them does not make the rest the child's; any other value is
    replaced whole (a ``concurrence``, an argument's value).
    """
    written = body.resolution.from_child
    if key in written:
        return True
    for size in range(len(key) - 1, 0, -1):
        prefix = key[:size]
        if prefix in written and size >= 3 and (prefix[-1] not in ("transitions", "arguments") or size >= 4):
            return True
    return False


def _real(path: str) -> str:
    from smdl.compose.references import _real as real

    return real(path)
