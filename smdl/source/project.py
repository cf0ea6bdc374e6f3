"""The source roots of one run: modules parsed once, names resolved across modules.

A name resolves to a class definition under the roots, to a base class smdl knows
(SMACH's ``State``, ``smdl.State``), to "exists but cannot be known" (an alias, a
module that is not under the roots, a star import from one), or to nothing. Only the
last lets a check say that a class is missing.
"""

from __future__ import annotations

import ast
import os

from smdl.source.modules import Module, read_module
from smdl.source.roots import SourceRoots

# Base classes known without reading their code: (module, name) -> kind.
SMACH = "smach"
SMDL = "smdl"
KNOWN = {
    ("smach", "State"): SMACH,
    ("smach.state", "State"): SMACH,
    ("smdl", "State"): SMDL,
    ("smdl.runtime", "State"): SMDL,
    ("smdl.runtime.state", "State"): SMDL,
}

_DEPTH = 20  # re-export chains and base classes followed at most this far
_MODULE_CUTOFF = 0.8  # a missing module's did-you-mean: a misspelt path, not another module


class ClassRef:
    """A class statement found under the roots."""

    __slots__ = ("module", "node")

    def __init__(self, module: Module, node: ast.ClassDef):
        self.module = module
        self.node = node

    @property
    def name(self) -> str:
        return self.node.name

    def __repr__(self) -> str:
        return f"ClassRef({self.module.name}.{self.node.name})"


class Known:
    """A base class smdl knows by name (see ``KNOWN``)."""

    __slots__ = ("kind",)

    def __init__(self, kind: str):
        self.kind = kind


class _Marker:
    __slots__ = ("label",)

    def __init__(self, label: str):
        self.label = label

    def __repr__(self) -> str:
        return self.label


UNKNOWN = _Marker("UNKNOWN")  # the name may exist, but what it is cannot be known
MISSING = _Marker("MISSING")  # certainly not defined


_KEPT = 4  # projects kept for reuse by later runs in the same process (see Project.reuse)
_kept: dict[tuple, Project] = {}


class Project:
    """Modules under the source roots, each read once, with name resolution between them."""

    @classmethod
    def reuse(cls, roots) -> Project:
        """A project of ``roots`` for a new run: the last run's, when none of what it read has changed.

        A process that validates again (an editor, a watch loop, a test suite) then parses
        nothing again. What the project read is checked first: the folders of the module
        index (a module added, removed or renamed changes its folder's mtime) and every
        module file (mtime and size).
        """
        key = (os.getcwd(), *(str(r) for r in roots))  # paths in findings are relative to the working directory
        project = _kept.pop(key, None)
        if project is None or not project.unchanged():
            project = cls(roots)
        project.reports = None
        _kept[key] = project
        while len(_kept) > _KEPT:
            _kept.pop(next(iter(_kept)))
        return project

    @staticmethod
    def forget() -> None:
        """Drop the projects kept for reuse (the next run reads everything again)."""
        _kept.clear()

    def unchanged(self) -> bool:
        """Whether every folder and module file this project read is as it was."""
        return self.roots.unchanged() and all(_stamp(path) == stamp for path, stamp in self._read.items())

    def __init__(self, roots):
        self.roots = SourceRoots(roots)
        self._read: dict[str, tuple | None] = {}  # module file -> its (mtime, size) when read
        self._modules: dict[str, Module | None] = {}
        self._facts: dict = {}  # (module, class) -> ClassFacts, filled by smdl.source.facts
        self._lookups: dict = {}  # (sound, named, module, class) of a state -> its Lookup (smdl.source.check_tree)
        self.reports = None  # what the --source checks said in this run (smdl.source.check_place.Reports)
        self._suggester = None  # did-you-mean over every module name under the roots (built on first use)

    def module(self, name: str) -> Module | None:
        """The parsed module ``name`` (cached), or None when it is not under the roots."""
        if name not in self._modules:
            file = self.roots.find(name)
            if file is not None:
                self._read[file.path] = _stamp(file.path)
            self._modules[name] = read_module(file) if file is not None else None
        return self._modules[name]

    def meant_module(self, name: str, class_name: str) -> str | None:
        """The module under the roots that a missing module ``name`` probably is, when it defines ``class_name``.

        Only a misspelling of the same dotted path: as many parts, and at least 0.8 similar
        (difflib); a module that shares words with it but is another one is not what was meant,
        nor one that would only move the problem (its module has no such class).
        """
        import difflib

        if self._suggester is None:
            from smdl.rules.suggest import Suggester

            self._suggester = Suggester(sorted(self.roots.index()))
        meant = self._suggester.best(name)
        if meant is None or meant == name or meant.count(".") != name.count("."):
            return None
        if difflib.SequenceMatcher(None, meant, name).ratio() < _MODULE_CUTOFF:
            return None
        module = self.module(meant)
        if module is None or module.tree is None or self.resolve_in(module, class_name) is MISSING:
            return None
        return meant

    def resolve(self, module_name: str, name: str, depth: int = 0):
        """What ``name`` is in module ``module_name``: ClassRef, Known, UNKNOWN or MISSING."""
        kind = KNOWN.get((module_name, name))
        if kind is not None:
            return Known(kind)
        module = self.module(module_name) if module_name else None
        if module is None:
            return UNKNOWN
        if module.tree is None:
            return UNKNOWN
        return self.resolve_in(module, name, depth)

    def resolve_in(self, module: Module, name: str, depth: int = 0):
        """What ``name`` is at the top level of ``module``."""
        if depth > _DEPTH:
            return UNKNOWN
        defs = module.classes.get(name)
        if defs:
            if len(defs) == 1 and name not in module.imports and name not in module.bound:
                return ClassRef(module, defs[0])
            return UNKNOWN
        if name in module.imports:
            source, attribute = module.imports[name]
            if attribute is None or not source:
                return UNKNOWN
            found = self.resolve(source, attribute, depth + 1)
            if found is MISSING and self.module(f"{source}.{attribute}") is not None:
                return UNKNOWN  # a submodule, imported by name
            return found
        if name in module.bound:
            value = module.bound[name]
            if isinstance(value, (ast.Name, ast.Attribute)):
                return self.resolve_expr(module, value, depth + 1)
            return UNKNOWN
        if module.dynamic:
            return UNKNOWN
        for source in module.stars:
            if not source:
                return UNKNOWN
            kind = KNOWN.get((source, name))
            if kind is not None:
                return Known(kind)
            star = self.module(source)
            if star is None or star.tree is None:
                return UNKNOWN
            if star.exports is not None and name not in star.exports:
                continue
            if star.exports is None and name.startswith("_"):
                continue
            found = self.resolve_in(star, name, depth + 1)
            if found is not MISSING:
                return found
        return MISSING

    def resolve_expr(self, module: Module, node: ast.expr, depth: int = 0):
        """What an expression such as ``State``, ``smach.State`` or ``pkg.mod.Cls`` names."""
        dotted = _dotted(node)
        if dotted is None:
            return UNKNOWN
        if len(dotted) == 1:
            return self.resolve_in(module, dotted[0], depth)
        head, rest = dotted[0], dotted[1:]
        if head in module.classes or head in module.bound:
            return UNKNOWN  # an attribute of a class or value: not followed
        if head not in module.imports:
            return UNKNOWN if module.dynamic or module.stars else MISSING
        source, attribute = module.imports[head]
        if not source:
            return UNKNOWN
        base = source if attribute is None else f"{source}.{attribute}"
        path = [base, *rest[:-1]]
        return self.resolve(".".join(path), rest[-1], depth + 1)


def _stamp(path):
    """``(mtime in ns, size)`` of a file, None when it cannot be read."""
    try:
        info = os.stat(path)
    except OSError:
        return None
    return info.st_mtime_ns, info.st_size


def _dotted(node):
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    parts.append(node.id)
    return parts[::-1]
