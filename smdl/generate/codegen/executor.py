"""The view-model of ``smdl generate executor``: a spec as the literals the template places.

Every value from the spec is turned into Python source here, by
:func:`smdl.generate.codegen.literal.python_literal`; the template only arranges them. The
runtime's modules are embedded by their syntax trees, so the executor runs the
runtime's own loop and driver.
"""

from __future__ import annotations

import os

from smdl import __version__
from smdl.generate.codegen.literal import needs_datetime, python_literal

TEMPLATE = "executor.py.j2"


def engine_source(extra_imports=(), composite: bool = False, more=()) -> str:
    """The runtime's core and driver as one block of source (see :mod:`smdl.generate.codegen.embed`).

    ``extra_imports`` (module names) join the merged import block; ``composite`` adds the
    engine of nested machines and concurrences (flat executors stay as they were);
    ``more`` (module names) are embedded last.
    """
    from smdl.generate.codegen.embed import embed, runtime_parts
    from smdl.generate.codegen.executor_tree import COMPOSITE

    return embed(runtime_parts((*(COMPOSITE if composite else ()), *more)), extra_imports)


def executor_context(spec, spec_name: str) -> dict:
    """Everything the template needs, as Python source strings.

    A root that declares ``[parameters]`` is compiled from its tree bound to placeholders
    (:mod:`smdl.generate.codegen.executor_params`), checked to differ from the validated tree in
    argument values only; the module binds them when it runs.
    """
    from smdl.generate.codegen.executor_params import check_only_values_differ, parameterised, parameters_literals, part

    context = _tree_context(spec, spec_name)
    values = list(part(context, "arguments"))
    parameters = parameterised(spec)
    if parameters is not None:
        marked = _tree_context(parameters.spec, spec_name)
        check_only_values_differ(context, marked, parameters.defaults)
        context = marked
        values = [*part(marked, "arguments"), parameters.defaults]
    extra = ("datetime",) if any(needs_datetime(value) for value in values) else ()
    more = ("smdl.generate.codegen.rootparams",) if parameters is not None else ()
    context["engine"] = engine_source(extra, context["tree"] is not None, more)
    context["parameters"] = parameters_literals(parameters.defaults) if parameters is not None else None
    return context


def _tree_context(spec, spec_name: str) -> dict:
    """The literals of one bound tree (the engine aside), read through the runtime's :class:`TreeTable`.

    A tree of one machine of leaves is written as the flat executor's ``TABLE`` (its root
    table); a deeper tree as the composite literals of :mod:`smdl.generate.codegen.executor_tree`.
    """
    from smdl.runtime.tree import TreeTable

    table = TreeTable(spec)
    tree = None
    if spec.is_composite:
        from smdl.generate.codegen.executor_tree import tree_context

        tree = tree_context(spec, spec_name, table)
    root = table.root.table
    plan = {} if tree is not None else root.plan
    return {
        "tree": tree,
        "version": __version__,
        "version_literal": python_literal(__version__),
        "spec_name": python_literal(os.path.basename(spec_name)),
        "sm_id": python_literal(spec.sm_id),
        "initial": python_literal(spec.initial_state),
        "outcomes": [python_literal(name) for name in spec.outcomes],
        "success": [python_literal(name) for name in spec.default_success_outcomes()],
        "transitions": [
            (python_literal(name), [(python_literal(o), python_literal(t)) for o, t in root.transitions[name].items()])
            for name in plan
        ],
        "plan": [
            (python_literal(name), python_literal(module), python_literal(class_name), python_literal(arguments))
            for name, (module, class_name, arguments) in plan.items()
        ],
        "arguments": [arguments for _, _, arguments in plan.values()],
    }


def generate_executor(spec, spec_name: str) -> str:
    """The executor module's text: same spec, same bytes."""
    from smdl.generate.templating import render

    return render(TEMPLATE, **executor_context(spec, spec_name))
