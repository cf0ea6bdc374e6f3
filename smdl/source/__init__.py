"""Reading the state classes a spec names, with ``ast``: never imported, never run.

:class:`Project` is one run's view of the source roots (each module parsed once);
:func:`lookup` finds a state's class and its facts (:mod:`smdl.source.facts`).
"""

from __future__ import annotations

from smdl.source.facts import ClassFacts, class_facts
from smdl.source.modules import Module
from smdl.source.project import MISSING, ClassRef, Project

__all__ = ["ClassFacts", "Lookup", "Project", "lookup"]


class Lookup:
    """Where a state's class was found, and its facts when it was."""

    NO_MODULE = "no-module"
    UNPARSED = "unparsed"
    NO_CLASS = "no-class"
    UNKNOWN = "unknown"  # exists, or may, but cannot be read
    FOUND = "found"

    __slots__ = ("status", "module", "facts", "meant")

    def __init__(self, status: str, module: Module | None = None, facts: ClassFacts | None = None, meant: str | None = None):
        self.status = status
        self.module = module
        self.facts = facts
        self.meant = meant  # NO_MODULE: the module under the roots probably meant, which defines the class

    def outcomes(self):
        return self.facts.outcomes if self.facts is not None else None

    def accepted(self):
        return self.facts.accepted if self.facts is not None else None


def lookup(project: Project, state) -> Lookup:
    """Find the class of ``state`` (a :class:`smdl.language.model.StateSpec`) under the project's roots."""
    if not state.named or not state.module or not state.class_name:
        return Lookup(Lookup.UNKNOWN)
    module = project.module(state.module)
    if module is None:
        return Lookup(Lookup.NO_MODULE, meant=project.meant_module(state.module, state.class_name))
    if module.tree is None:
        return Lookup(Lookup.UNPARSED, module)
    found = project.resolve_in(module, state.class_name)
    if found is MISSING:
        return Lookup(Lookup.NO_CLASS, module)
    if not isinstance(found, ClassRef) or not state.sound:
        return Lookup(Lookup.UNKNOWN, module)  # a table with schema errors: its class is found, not checked against it
    return Lookup(Lookup.FOUND, module, class_facts(project, found))
