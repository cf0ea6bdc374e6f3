"""Resolve every machine body of a run: references (R1), cycles, inheritance (R2), checks.

The work is iterative, never recursive, so a 200-deep chain of files cannot exhaust
the stack: files are loaded breadth-first from a worklist, bodies are ordered by a
depth-first search with an explicit stack (a reference to a body still on the stack
closes a cycle: SM114, and that edge is dropped), and each body is then resolved after
everything it references. A body is resolved over its fully resolved parent with
:func:`smdl.language.inherit.merge`, built into an unbound :class:`smdl.language.model.MachineSpec`, its
composite states linked to the specs of the bodies they name, and checked once.
"""

from __future__ import annotations

import os

from smdl.compose import references
from smdl.compose.bodies import ROOT_BODY, discover
from smdl.compose.place import place
from smdl.compose.references import CYCLE, UNRESOLVED, describe, split
from smdl.rules.diagnostics import VALUE, name


class Run:
    """Everything one run has loaded and resolved: files by real path, their bodies."""

    def __init__(self, within: str | None = None):
        self.files = references.Files()
        self.within = references.Within(within, self.files.real)
        self.pending: list = []  # bodies not resolved yet
        self.first_use: dict = {}  # real path -> (referring Loaded, key path) of its first use from another file
        self.prepared: set = set()  # real paths whose bodies are known
        self.linked: set = set()  # real paths whose references are resolved

    def load(self, path: str, text: str | None = None):
        """Load ``path`` and every file it references; resolve and check all their bodies."""
        loaded = self.files.load(path, text)
        self._load_all(loaded)
        self._resolve_pending()
        return loaded

    # -- loading and references ----------------------------------------------------

    def _prepare(self, loaded):
        """Schema findings and bodies of a newly loaded file (no references followed)."""
        if loaded.real in self.prepared:
            return
        self.prepared.add(loaded.real)
        if loaded.document is None or loaded.reason:
            return
        _schema(loaded)
        loaded.bodies = discover(loaded)
        self.pending.extend(loaded.bodies.values())

    def _load_all(self, start):
        queue = [start]
        while queue:
            loaded = queue.pop(0)
            self._prepare(loaded)
            if loaded.real in self.linked:
                continue
            self.linked.add(loaded.real)
            for body in list(loaded.bodies.values()):
                for ref in body.refs:
                    if ref.target is None:
                        queue.extend(self._link(body, ref))

    def _link(self, body, ref) -> list:
        """Resolve one reference string; SM113 at it when it cannot be. Returns files to load."""
        if not ref.text:  # `machine = ""`: the schema's SM004 says it; it names nothing, not this file
            ref.broken = True
            return []
        path, machine = split(ref.text)
        file = body.file
        new = []
        if path:
            base = os.path.dirname(file.path)
            target_path = path if os.path.isabs(path) else os.path.join(base, path)
            outside = self.within.refuses(file.path, target_path)
            if outside is not None:
                message = f"Reference {name(ref.text)} cannot be resolved: `{target_path}` is outside {outside}; it is not read"
                return self._unresolved(body, ref, message)
            known = self.files.known(target_path)
            file = known or self.files.load(target_path)
            if known is None:
                new.append(file)
            self._prepare(file)  # its bodies name the target; its references are followed later
            if file.real != body.file.real:
                self.first_use.setdefault(file.real, (body.file, ref.key))
        if file.reason or file.document is None:
            return self._unresolved(body, ref, describe(ref.text, file, machine))
        target = file.bodies.get(("machines", machine) if machine is not None else ROOT_BODY)
        if target is None:
            if machine is None:
                message = f"Reference {name(ref.text)} cannot be resolved: `{file.path}` is a library without a root machine; name one with `#NAME`"
                return self._unresolved(body, ref, message)
            return self._unresolved(body, ref, describe(ref.text, file, machine))
        ref.target = target
        return new

    def _unresolved(self, body, ref, message) -> list:
        ref.broken = True
        body.file.diagnostics.append(UNRESOLVED(message, ref.key, VALUE))
        return []

    # -- order, cycles, resolution -------------------------------------------------------

    def _resolve_pending(self):
        from smdl.compose.build import resolve_body

        for body in self._order():
            place(body, resolve_body(body), self)
        self.pending = []

    def _order(self) -> list:
        """Bodies after everything they reference; SM114 at each reference closing a cycle."""
        order = []
        on_stack: dict = {}
        for start in self.pending:
            if start.done or start in on_stack:
                continue
            stack = [(start, iter(start.refs))]
            on_stack[start] = 0
            while stack:
                body, refs = stack[-1]
                ref = next(refs, None)
                if ref is None:
                    stack.pop()
                    del on_stack[body]
                    body.done = True
                    order.append(body)
                    continue
                target = ref.target
                if target is None or ref.broken or target.done:
                    continue
                if target in on_stack:
                    self._cycle(body, ref, [b for b, _ in stack[on_stack[target]:]])
                    continue
                on_stack[target] = len(stack)
                stack.append((target, iter(target.refs)))
        return order

    def _cycle(self, body, ref, chain):
        ref.broken = True
        loop = [*chain, chain[0]]
        if len(loop) > 8:  # a long chain: its ends say where it starts and closes
            shown = [f"`{b.label}`" for b in loop[:4]] + ["…"] + [f"`{b.label}`" for b in loop[-3:]]
        else:
            shown = [f"`{b.label}`" for b in loop]
        labels = " → ".join(shown)
        how = "extends" if ref.kind == "extends" else "contains"
        message = f"Reference cycle: {name(body.label)} {how} {name(ref.text or ref.target.label)}, which leads back to it ({labels})"
        body.file.diagnostics.append(CYCLE(message, ref.key, VALUE))


def _schema(loaded):
    """The schema findings of a whole file, once (each body's share is read by the resolver)."""
    from smdl.language import schema

    loaded.diagnostics.extend(schema.check(loaded.document, loaded.dialect.words()))
