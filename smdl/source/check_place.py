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

from smdl.rules.diagnostics import VALUE

_SHOWN = 6  # uses named in a message or as related locations


class Reports:
    """The source findings of one run: file results by real path, what was said already."""

    def __init__(self):
        self.results: dict = {}  # real path -> its FileResult in this run
        self.pending: list = []  # results not indexed yet: real paths cost a system call each
        self.said: dict = {}  # id of a result -> (the result, {(key, code, message)} added to it)

    def register(self, result) -> None:
        """The results of one validated spec (the file itself and those its tree uses)."""
        self.pending.extend((result, *result.others))

    def result(self, real: str):
        """The result of the file at real path ``real`` in this run, or None."""
        if real not in self.results and self.pending:
            for each in self.pending:  # a later result of the same file replaces an earlier one
                self.results[_real(each.path)] = each
            self.pending = []
        return self.results.get(real)

    def new(self, result, ident) -> bool:
        """Whether ``ident`` (key, code, message) was not added to ``result`` yet; it counts as added now."""
        entry = self.said.setdefault(id(result), (result, set()))
        if ident in entry[1]:
            return False
        entry[1].add(ident)
        return True


class _Finding:
    __slots__ = ("diagnostic", "file", "uses", "scopes", "extra")

    def __init__(self, diagnostic, file):
        self.diagnostic = diagnostic
        self.file = file  # the FileResult it goes into
        self.uses: list = []  # the scopes in which it was found, in tree order
        self.scopes = 0  # how many uses the bodies it was found in have
        self.extra: list = []  # related locations added here (inherited by, used as)


def merge(reports: Reports, root_result, found_by_scope) -> list:
    """``[(FileResult, [diagnostics])]`` to add, one per declaration, for ``[(scope, diagnostics)]``."""
    uses_of_body: dict = {}
    for scope, _ in found_by_scope:
        uses_of_body[id(scope.body)] = uses_of_body.get(id(scope.body), 0) + 1
    merged: dict = {}
    for scope, diagnostics in found_by_scope:
        for diagnostic in diagnostics:
            owner, key, inherited = _owner(scope.body, tuple(diagnostic.key))
            target = root_result if owner is None else reports.result(owner.file.real) or root_result
            full = (owner.prefix if owner is not None else ()) + key
            ident = (id(target), full, diagnostic.code, diagnostic.message)
            finding = merged.get(ident)
            if finding is None:
                finding = merged[ident] = _Finding(diagnostic._replace(key=full), target)
                if inherited:
                    finding.extra.append(_here(scope.body, ("extends",), f"inherited by `{scope.body.label}`"))
            if scope not in finding.uses:
                finding.uses.append(scope)
    out: dict = {}
    for ident, finding in merged.items():
        if not reports.new(finding.file, ident[1:]):
            continue
        total = sum(uses_of_body[b] for b in {id(s.body) for s in finding.uses})
        out.setdefault(id(finding.file), (finding.file, []))[1].append(_final(finding, total))
    return list(out.values())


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
