"""The machine definitions of a composed spec, and where each is used.

Generated tests are compositional: each distinct machine definition gets one test
module, whatever the number of its uses, and runs alone (as bound at its first use,
addressed by that use's path from the root), with its composite states scripted whole.
A definition is told apart by the file it is written in, its ``sm_id`` and its shape
(states, kinds, transitions): two uses of ``pick.toml`` are one definition, whatever
parameters they bind.
"""

from __future__ import annotations

import os
from typing import NamedTuple

from smdl.language.read import read_regular


class Definition(NamedTuple):
    spec: object  # the bound MachineSpec of its first use
    path: tuple  # that use's path from the root (() for the root)
    uses: tuple  # every use's path, in walk order
    label: str  # how the first use names it: `pick.toml`, `#place`, `inline`, or the root file


def uses(root):
    """``(machine, path, label)`` for every machine of the tree, depth first (the root first)."""
    found = [(root, (), None)]
    stack = [(root, ())]
    while stack:
        machine, path = stack.pop(0)
        for name, state in machine.descriptions.items():
            for where, holder in _holders(state, (*path, name)):
                label = holder.reference if holder.reference is not None else "inline"
                found.append((holder.machine, where, label))
                stack.append((holder.machine, where))
    return found


def _holders(state, where):
    """The states (or branches) below ``state`` that hold a machine, with their paths."""
    if state.kind == "machine" and state.machine is not None:
        return [(where, state)]
    if state.kind == "concurrence" and state.concurrence is not None:
        held = []
        for name, branch in state.concurrence.branches.items():
            held += _holders(branch, (*where, name))
        return held
    return []


def _shape(machine) -> tuple:
    return tuple(
        (name, state.kind, tuple(state.transitions.items())) for name, state in machine.descriptions.items()
    )


def definitions(root, root_name: str) -> list:
    """The distinct machine definitions of the tree, each with its uses, the root's first."""
    by_key: dict = {}
    for machine, path, label in uses(root):
        key = (machine.source_path, machine.sm_id, _shape(machine))
        if key in by_key:
            by_key[key]["uses"].append(path)
        else:
            by_key[key] = {"spec": machine, "path": path, "uses": [path], "label": label or root_name}
    return [Definition(d["spec"], d["path"], tuple(d["uses"]), d["label"]) for d in by_key.values()]


def extends_chain(machine, label: str) -> list:
    """The ``extends`` chain of a definition, as references (``pick_bottle.toml``), nearest parent first.

    Read from the files themselves (the resolved model keeps no chain); an inline machine's
    chain is not followed. Broken or cyclic chains cannot reach here (the spec is valid).
    """
    import tomli

    source = machine.source_path
    if source is None or label == "inline":
        return []
    name = label.split("#", 1)[1] if "#" in label else None
    chain: list = []
    seen = set()
    while (os.path.abspath(source), name) not in seen:
        seen.add((os.path.abspath(source), name))
        try:
            document = tomli.loads(read_regular(source).decode("utf-8"))
        except (OSError, ValueError):
            return chain
        body = document if name is None else document.get("machines", {}).get(name, {})
        parent = body.get("extends") if isinstance(body, dict) else None
        if not isinstance(parent, str):
            return chain
        chain.append(parent)
        file_part, _, name_part = parent.partition("#")
        if file_part:
            source = os.path.join(os.path.dirname(source), file_part)
        name = name_part or None
    return chain


def path_text(path) -> str:
    return "/".join(path)
