"""Composition: `extends`, named and nested machines, parameters, concurrences.

A spec that uses none of these (a *flat* spec) never comes here: the pipeline checks
it exactly as before. For one that does (:func:`uses_composition`), :func:`validate`
loads the file and everything it references (each file once per run, keyed by real
path: :mod:`smdl.compose.references`), resolves every machine body of every loaded
file (:mod:`smdl.compose.resolve`, :mod:`smdl.compose.build`: inheritance first,
then checks per machine) and returns one :class:`smdl.language.result.FileResult` per file,
each finding in the file that holds the text at fault.

The tree API, for the runtime, diagrams and test generators (:mod:`smdl.language.model`):

- ``result.spec`` of the root file is the bound root :class:`~smdl.language.model.MachineSpec`
  (None for a library, a file with only ``[machines]``). ``spec.is_composite`` says
  whether any state nests; ``spec.walk()`` yields every machine of the tree.
- ``MachineSpec.path`` is the tuple of state (and branch) names from the root,
  ``()`` for the root; ``MachineSpec.source_path`` the file the machine is written in;
  ``MachineSpec.parameters`` its bound parameter values (None if it declares none).
- ``StateSpec.kind`` is ``"leaf"``, ``"machine"`` or ``"concurrence"``;
  ``StateSpec.machine`` the nested bound MachineSpec of a machine state (its
  ``arguments`` are the parameter binding); ``StateSpec.reference`` the string
  written (None inline); ``StateSpec.concurrence`` a
  :class:`~smdl.language.model.ConcurrenceSpec` (``branches``, ``outcome_map`` in document
  order, ``default_outcome``, ``preempt``, ``outcomes``) whose branches are
  StateSpecs without transitions.
- Inheritance is resolved: a spec that only uses ``extends`` is a flat tree.
"""

from __future__ import annotations

import os

_TOP = ("extends", "machines", "parameters")
_STATE = ("machine", "concurrence", "remove", "replace")


def uses_composition(document) -> bool:
    """Whether a parsed TOML document uses any composition key (cheap: top level and state tables)."""
    if not isinstance(document, dict):
        return False
    if any(key in document for key in _TOP):
        return True
    table = document.get("state_descriptions")
    if not isinstance(table, dict):
        return False
    for body in table.values():
        if isinstance(body, dict) and ("machine" in body or "concurrence" in body or "remove" in body or "replace" in body):
            return True
    return False


class Session:
    """One run of smdl: files read once, each file's results reported once."""

    def __init__(self, within: str | None = None):
        from smdl.compose.resolve import Run

        self.run = Run(within)
        self.reported: set = set()  # real paths already returned as results

    def has_reported(self, path: str) -> bool:
        from smdl.compose.references import _real

        return _real(path) in self.reported

    def mark_reported(self, path: str, text: str | None = None) -> None:
        """A file validated outside composition (a flat spec): not reported, nor read, again when referenced."""
        from smdl.compose.references import _real

        self.reported.add(_real(path))
        if text:
            self.run.files.remember(path, text)

    def files_of(self, path: str) -> list:
        """``(path, text)`` of each file the machines of ``path`` reference, transitively, in load
        order (``path`` itself left out); empty when this session never loaded ``path``."""
        from smdl.compose.references import _real

        start = self.run.files.by_real.get(_real(path))
        if start is None:
            return []
        seen = {start.real}
        queue = [start]
        found = []
        while queue:
            loaded = queue.pop(0)
            for body in (loaded.bodies or {}).values():
                for ref in body.refs:
                    target = ref.target.file if ref.target is not None else None
                    if target is not None and target.real not in seen:
                        seen.add(target.real)
                        found.append(target)
                        queue.append(target)
        found.sort(key=lambda f: f.order)
        return [(f.path, f.text) for f in found]

    def validate(self, path: str, text: str | None = None):
        """``(root result or None if already reported, results of other newly loaded files)``."""
        from smdl.language.result import no_gc

        with no_gc():
            return self._validate(path, text)

    def _validate(self, path, text):
        root = self.run.load(path, text)
        files = sorted(self.run.files.by_real.values(), key=lambda f: f.order)
        others = []
        root_result = None
        for loaded in files:
            if loaded.real in self.reported:
                continue
            if loaded is not root and (loaded.reason or loaded.document is None):
                continue  # a broken reference is SM113 at the reference only
            self.reported.add(loaded.real)
            result = _result(loaded, self.run, loaded is root)
            if loaded is root:
                root_result = result
            else:
                others.append(result)
        return root_result, others


def validate(path: str, text: str | None = None, session: Session | None = None):
    """Validate a composed spec: ``[root result, *results of the files it references]``."""
    session = session or Session()
    root, others = session.validate(path, text)
    return ([root] if root is not None else []) + others


def _result(loaded, run, is_root):
    from smdl.language.result import FileResult, locate

    spec = _tree(loaded) if is_root else None
    diagnostics = list(loaded.diagnostics)
    if not is_root:
        diagnostics = [_used_at(d, loaded, run) for d in diagnostics]
    located = locate(diagnostics, loaded.text, loaded.dialect, loaded.document)
    return FileResult(loaded.path, located, spec, text=loaded.text, dialect=loaded.dialect, document=loaded.document)


def _used_at(diagnostic, loaded, run):
    use = run.first_use.get(loaded.real)
    if use is None:
        return diagnostic
    referrer, key = use
    line, column, _, _ = referrer.locator.span(key, "value")
    return diagnostic._replace(related=diagnostic.related + ((referrer.path, line, column, f"`{os.path.basename(loaded.path)}` is used here"),))


def _tree(loaded):
    from smdl.compose.bodies import ROOT_BODY
    from smdl.compose.references import UNRESOLVED
    from smdl.compose.tree import NotATable, TooLarge, instantiate
    from smdl.rules.diagnostics import ERROR as SEVERITY_ERROR
    from smdl.rules.gates import WRONG_TYPE

    body = loaded.bodies.get(ROOT_BODY)
    if body is None or body.failed or body.spec is None:
        return None
    try:
        return instantiate(body.spec)
    except TooLarge as exc:
        where = "/".join(exc.args[0])
        message = f"The machine expands to more than 100000 nested machine uses (at `{where}`); reuse fewer levels"
        loaded.diagnostics.append(UNRESOLVED(message, (), "file"))
        return None
    except NotATable as exc:  # a using state binds a non-table to a whole-table parameter
        if not any(d.severity == SEVERITY_ERROR for d in loaded.diagnostics):  # else that error is the cause
            loaded.diagnostics.append(WRONG_TYPE(f"{str(exc)[0].upper()}{str(exc)[1:]}", (), "file"))
        return None
