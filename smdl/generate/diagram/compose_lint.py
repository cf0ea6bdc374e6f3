"""Lint marks of a composed machine: each finding placed on the machines of the tree it is about.

A finding's ``subject`` names a state, outcome or transition of *one machine body*; which
body is told by the file it was reported in and the start of its key path (the body's
prefix: ``()`` for a file's root machine, ``("machines", NAME)`` for a named one, the
state's key path plus ``("machine",)`` for an inline one). Every use of that body in the
tree gets the mark, so a finding in ``scan.toml`` shows in each cluster drawing it. A
finding about text a machine inherits through ``extends`` is reported at the parent's body
and marks the machines that use the parent directly.
"""

from __future__ import annotations

import os

from smdl.generate.diagram import graph as g
from smdl.language.model import CONCURRENCE, MACHINE
from smdl.rules import diagnostics as d


def _real(path) -> str:
    return os.path.realpath(path) if path else ""


def bodies(spec) -> dict:
    """``(real file, prefix) -> [machine path, ...]`` for every machine of the tree."""
    found: dict = {}
    work = [(spec, ())]
    while work:
        machine, prefix = work.pop()
        found.setdefault((_real(machine.source_path), prefix), []).append(machine.path)
        for name, state in machine.descriptions.items():
            work.extend(_nested(state, prefix + ("state_descriptions", name)))
    return found


def _nested(state, key):
    if state.kind == MACHINE and state.machine is not None:
        yield state.machine, _prefix(state.reference, key + ("machine",))
    elif state.kind == CONCURRENCE and state.concurrence is not None:
        for branch_name, branch in state.concurrence.branches.items():
            yield from _nested(branch, key + ("concurrence", "branches", branch_name))


def _prefix(reference, inline_key) -> tuple:
    if reference is None:
        return inline_key
    _, _, name = reference.partition("#")
    return ("machines", name) if name else ()


def findings(spec, results) -> dict:
    """Lint marks keyed ``(kind, full path)``: ``("state", ("PICK", "GRASP"))``, ...

    ``results`` are the validation results of the tree's files, the root's first: its
    findings are about the root's file whatever path it was read under.

    Keys: ``(state|outcome, path)``, ``("transition", state path + (outcome,))``,
    ``("initial", state path)`` for each state of an SM103, ``("initial", machine path)``
    for SM102 (only the root's is drawn: nested machines have no start dot).
    """
    where = bodies(spec)
    by_file: dict = {}
    for key in where:
        by_file.setdefault(key[0], []).append(key[1])
    marks: dict = {}
    root = _real(spec.source_path)
    for number, result in enumerate(results):
        file = root if number == 0 else _real(result.path)  # the root's result may name text or a child of --parent
        prefixes = by_file.get(file)
        if not prefixes:
            continue
        for diagnostic in result.diagnostics:
            mark = g._BY_CODE.get(diagnostic.code)
            if mark is None or not diagnostic.subject:
                continue
            prefix = _longest(prefixes, tuple(diagnostic.key))
            if prefix is None:
                continue
            for path in where[(file, prefix)]:
                for key in _keys(diagnostic.subject, path):
                    marks.setdefault(key, set()).add(mark)
                if diagnostic.code == "SM101" and diagnostic.silenced:  # it cuts states off in that machine
                    marks.setdefault((CUT, path), set()).add(g.CUT_OFF)
    return marks


CUT = "cut"  # ("cut", machine path): an SM101 in that machine cuts states and outcomes off


def _longest(prefixes, key):
    best = None
    for prefix in prefixes:
        if key[: len(prefix)] == prefix and (best is None or len(prefix) > len(best)):
            best = prefix
    return best


def _keys(subject, path) -> list:
    kind = subject[0]
    if kind in (d.STATE, d.OUTCOME) and len(subject) == 2:
        return [(kind, path + (subject[1],))]
    if kind == d.TRANSITION and len(subject) >= 3:  # several transitions: (kind, s, o, [s, o]..., target)
        return [(kind, path + tuple(subject[i : i + 2])) for i in range(1, max(len(subject) - 2, 2), 2)]
    if kind == d.INITIALS:
        return [(kind, path + (state,)) for state in subject[1:]] or [(kind, path)]
    return []
