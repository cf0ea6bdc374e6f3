"""The composite part of ``smdl generate executor``: a resolved tree as the literals it embeds.

The tree is resolved and bound when the spec is validated; here it is read through the
runtime's own :class:`~smdl.runtime.tree.TreeTable` (so the executor's plan is exactly
the one ``smdl run`` builds) and written as ``MACHINES``, ``CONCURRENCES`` and ``PLAN``,
which :mod:`smdl.runtime.frozen` reads back in the executor. A flat spec's tree is written
as the flat executor's ``TABLE`` instead (:mod:`smdl.generate.codegen.executor`).
"""

from __future__ import annotations

import os

from smdl.generate.codegen.literal import python_literal
from smdl.runtime.tree import TreeTable, path_key

# The modules a composite executor embeds after the flat runtime's (see smdl.generate.codegen.embed).
COMPOSITE = (
    "smdl.runtime.progress",
    "smdl.runtime.tree",
    "smdl.runtime.nested",
    "smdl.runtime.concurrent",
    "smdl.runtime.composed",
    "smdl.runtime.frozen",
)


def source_files(spec, spec_name: str) -> list[str]:
    """Every file a machine of the tree is written in, in resolution order (the root's first),
    relative to the root's folder so the output does not depend on where the files are."""
    root = spec.source_path or spec_name
    folder = os.path.dirname(os.path.abspath(root))
    names: list[str] = []
    for machine in spec.walk():
        path = machine.source_path or root
        name = os.path.relpath(os.path.abspath(path), folder).replace(os.sep, "/")
        if name not in names:
            names.append(name)
    return names


def tree_context(spec, spec_name: str, table: TreeTable | None = None) -> dict:
    """The composite literals the template places: machines, concurrences and leaves by path.

    ``table`` is the spec's :class:`TreeTable`, when already built.
    """
    table = table if table is not None else TreeTable(spec)
    nodes = sorted(table.root.walk(), key=lambda node: node.path)
    machines = [(python_literal(path_key(node.path)), _machine(node)) for node in nodes]
    concurrences = [
        (python_literal(path_key(concurrence.path)), {
            "branches": python_literal({name: branch.kind for name, branch in concurrence.branches.items()}),
            "outcome_map": python_literal({k: dict(v) for k, v in concurrence.outcome_map.items()}),
            "default": python_literal(concurrence.default),
            "preempt": python_literal(concurrence.preempt),
        })
        for node in nodes for state in node.concurrences.values() for concurrence in state.walk()  # inner ones too
    ]
    plan = [
        (python_literal(key), python_literal(module), python_literal(class_name), python_literal(dict(arguments)))
        for key, (module, class_name, arguments) in table.plan.items()
    ]
    return {
        "sources": [python_literal(name) for name in source_files(spec, spec_name)],
        "machines": machines,
        "concurrences": concurrences,
        "plan": plan,
        "arguments": [arguments for _, _, arguments in table.plan.values()],
    }


def _machine(node) -> dict:
    table = node.table
    return {
        "sm_id": python_literal(table.sm_id),
        "initial": python_literal(table.initial),
        "outcomes": python_literal(list(table.outcomes)),
        "success": python_literal(list(table.success)),
        "states": [
            (python_literal(name), python_literal(node.kinds[name]), python_literal(dict(row)))
            for name, row in table.transitions.items()
        ],
    }
