"""The view-model of ``smdl generate executor``: a spec as the literals the template places.

Every value from the spec is turned into Python source here, by
:func:`smdl.codegen.literal.python_literal`; the template only arranges them. The
engine's source is embedded as it is, so the executor runs the runtime's own loop.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

from smdl import __version__
from smdl.codegen.literal import needs_datetime, python_literal

TEMPLATE = "executor.py.j2"


def engine_source(extra_imports=()) -> str:
    """The engine module's source without its docstring (the executor has its own).

    ``extra_imports`` (module names) join the engine's own import block, in the
    order a linter expects: plain imports sorted, then the ``from`` imports.
    """
    from smdl.runtime import engine

    text = Path(engine.__file__).read_text(encoding="utf-8")
    tree = ast.parse(text)
    lines = text.splitlines(keepends=True)
    imports = [node for node in tree.body if isinstance(node, (ast.Import, ast.ImportFrom))]
    start, end = imports[0].lineno - 1, imports[-1].end_lineno
    plain = [line for line in lines[start:end] if line.startswith("import ")]
    plain += [f"import {name}\n" for name in extra_imports]
    froms = [line for line in lines[start:end] if line.startswith("from ")]
    body = "".join(sorted(set(plain)) + froms) + "".join(lines[end:])
    return body.strip("\n") + "\n"


def executor_context(spec, spec_name: str) -> dict:
    """Everything the template needs, as Python source strings."""
    plan = [
        (
            python_literal(name),
            python_literal(state.module),
            python_literal(state.class_name),
            python_literal(spec.state_arguments(name)),
        )
        for name, state in spec.descriptions.items()
    ]
    transitions = [
        (python_literal(name), [(python_literal(o), python_literal(t)) for o, t in state.transitions.items()])
        for name, state in spec.descriptions.items()
    ]
    arguments = [spec.state_arguments(name) for name in spec.descriptions]
    extra = ("datetime",) if any(needs_datetime(value) for value in arguments) else ()
    return {
        "version": __version__,
        "version_literal": python_literal(__version__),
        "spec_name": python_literal(os.path.basename(spec_name)),
        "engine": engine_source(extra),
        "sm_id": python_literal(spec.sm_id),
        "initial": python_literal(spec.initial_state),
        "outcomes": [python_literal(name) for name in spec.outcomes],
        "success": [python_literal(name) for name in spec.default_success_outcomes()],
        "transitions": transitions,
        "plan": plan,
    }


def generate_executor(spec, spec_name: str) -> str:
    """The executor module's text: same spec, same bytes."""
    from smdl.templating import render

    return render(TEMPLATE, **executor_context(spec, spec_name))
