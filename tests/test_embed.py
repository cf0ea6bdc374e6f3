"""Embedding runtime modules into an executor by their syntax trees (smdl.generate.codegen.embed)."""

from __future__ import annotations

import ast
import importlib

import pytest

from smdl.generate.codegen.embed import RUNTIME, Part, defined_names, embed, runtime_parts

WRAPPED = '''"""A module whose imports are wrapped over several lines."""

import os
from collections.abc import (
    Callable,
    Mapping,
)
from typing import (Any,
                    cast)

# The comment above a function stays with it.
def describe(values: Mapping[str, Any], show: Callable[[Any], str] = repr) -> str:
    return os.sep.join(show(cast(Any, v)) for v in values.values())
'''


def test_wrapped_imports_are_taken_whole():
    text = embed([Part("wrapped", WRAPPED)])
    compile(text, "<executor>", "exec")
    namespace: dict = {}
    exec(text, namespace)  # noqa: S102 -- our own generated text
    assert namespace["describe"]({"a": 1, "b": "x"}) == "1" + __import__("os").sep + "'x'"
    assert "from collections.abc import Callable, Mapping" in text
    assert "from typing import Any, cast" in text
    assert "# The comment above a function stays with it." in text
    assert "A module whose imports" not in text  # the module docstring is the executor's own


def test_partial_embedding_takes_only_the_names_and_the_imports_they_use():
    text = embed([Part("wrapped", WRAPPED + "\nimport json\n\n\ndef other():\n    return json.dumps(1)\n", ["describe"])])
    tree = ast.parse(text)
    assert [n.name for n in tree.body if isinstance(n, ast.FunctionDef)] == ["describe"]
    assert "import json" not in text


def test_smdl_imports_must_name_what_is_embedded_before():
    first = Part("smdl.one", "def helper():\n    return 1\n")
    second = Part("smdl.two", "from smdl.one import helper\n\n\ndef use():\n    return helper()\n")
    text = embed([first, second])
    assert "from smdl" not in text
    namespace: dict = {}
    exec(text, namespace)  # noqa: S102
    assert namespace["use"]() == 1
    with pytest.raises(ValueError, match="not embedded before it"):
        embed([second, first])
    with pytest.raises(ValueError, match="`from smdl.x import name` only"):
        embed([first, Part("smdl.three", "import smdl.one\n")])


def test_a_name_defined_twice_is_refused():
    with pytest.raises(ValueError, match="`helper` is defined by both `a` and `b`"):
        embed([Part("a", "def helper():\n    pass\n"), Part("b", "helper = 2\n")])


def test_a_missing_selected_name_is_refused():
    with pytest.raises(ValueError, match="defines no absent"):
        embed([Part("a", "x = 1\n", ["absent"])])


def test_the_executor_carries_every_runtime_name():
    text = embed(runtime_parts())
    carried = {name for node in ast.parse(text).body for name in defined_names(node)}
    for module, names in RUNTIME:
        tree = ast.parse(importlib.import_module(module).__loader__.get_source(module))  # type: ignore[union-attr]
        wanted = set(names) if names else {name for node in tree.body for name in defined_names(node)}
        assert wanted <= carried, (module, wanted - carried)


def test_executor_template_names_do_not_shadow_embedded_ones():
    import smdl
    from smdl.generate.codegen.executor import generate_executor

    spec = smdl.loads(
        'sm_id = "m"\nstates = ["A"]\noutcomes = ["DONE"]\n[state_descriptions.A]\nstate_module_name = "x"\n'
        'state_class_name = "Y"\ninitial_state = true\n[state_descriptions.A.transitions]\ndone = "DONE"\n'
    ).spec
    names = [name for node in ast.parse(generate_executor(spec, "m.toml")).body for name in defined_names(node)]
    assert sorted({n for n in names if names.count(n) > 1}) == []
