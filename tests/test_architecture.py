"""The shape of smdl, read from its imports with ``ast`` (imports inside functions count too).

- no import circle among smdl's modules, inside a package or across packages;
- each module imports only its own layer and the layers below it (:data:`LAYERS`,
  bottom first; docs/architecture.md draws the same order);
- at most 8 modules loose at the top of ``smdl/``;
- the rule catalogue is complete, and the registry imports none of its users;
- the code table in the docs is the one the registry makes.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest
from conftest import ROOT

PACKAGE = ROOT / "smdl"

# Bottom first. A module belongs to the first layer whose prefix names it (longest prefix wins).
LAYERS = [
    ("base", ("smdl", "smdl.exit_codes", "smdl.fileio", "smdl.resources")),
    ("rules", ("smdl.rules",)),
    ("language", ("smdl.language",)),
    ("checks", ("smdl.checks",)),
    ("compose", ("smdl.compose",)),
    ("source", ("smdl.source",)),
    ("validate", ("smdl.validate",)),
    ("report", ("smdl.report",)),
    ("runtime", ("smdl.runtime",)),
    ("store", ("smdl.store",)),
    ("generate", ("smdl.generate",)),
    ("monitor", ("smdl.monitor",)),
    ("lsp", ("smdl.lsp",)),
    ("cli", ("smdl.cli", "smdl.lint", "smdl.entry", "smdl.__main__")),
]
MAX_TOP_LEVEL = 8


def modules() -> dict:
    """``{dotted name: (path, is_package)}`` of every module of smdl."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(ROOT).with_suffix("").parts)
        package = parts[-1] == "__init__"
        if package:
            parts = parts[:-1]
        found[".".join(parts)] = (path, package)
    return found


MODULES = modules()


def imports_of(name: str) -> set:
    """The smdl modules ``name`` imports, anywhere in its body (``from smdl.x import y``: ``smdl.x.y``
    when that is a module, else ``smdl.x``)."""
    path, package = MODULES[name]
    here = name if package else name.rpartition(".")[0]
    wanted = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            wanted.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = here.split(".")[: len(here.split(".")) - node.level + 1]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            for alias in node.names:
                wanted.add(f"{module}.{alias.name}" if f"{module}.{alias.name}" in MODULES else module)
    found = set()
    for target in wanted:
        while target not in MODULES and "." in target:
            target = target.rpartition(".")[0]
        if target in MODULES and target != name and target.startswith("smdl"):
            found.add(target)
    return found


GRAPH = {name: imports_of(name) for name in MODULES}


def layer_of(name: str) -> int:
    best, rank = -1, None
    for index, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (name == prefix or name.startswith(prefix + ".")) and len(prefix) > best:
                best, rank = len(prefix), index
    assert rank is not None, f"{name} is in no layer: add it to LAYERS"
    return rank


def circles(graph) -> list:
    """Strongly connected components of more than one module (Tarjan, without recursion)."""
    index, low, on_stack, stack, found = {}, {}, set(), [], []
    counter = 0
    for start in graph:
        if start in index:
            continue
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            node, edges = work[-1]
            target = next(edges, None)
            if target is not None:
                if target not in index:
                    index[target] = low[target] = counter
                    counter += 1
                    stack.append(target)
                    on_stack.add(target)
                    work.append((target, iter(sorted(graph[target]))))
                elif target in on_stack:
                    low[node] = min(low[node], index[target])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = set()
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.add(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(component)
    return found


def test_the_import_reader_sees_imports_inside_functions():
    assert "smdl.validate.pipeline" in GRAPH["smdl.lint"]  # imported inside collect()
    assert "smdl.compose" in GRAPH["smdl.validate"]  # imported inside a property


def test_the_circle_finder_finds_circles():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [{"a", "b", "c"}]
    assert circles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle():
    assert [sorted(c) for c in circles(GRAPH)] == []


def test_every_module_imports_only_its_layer_and_below():
    upward = [
        f"{name} ({LAYERS[layer_of(name)][0]}) imports {target} ({LAYERS[layer_of(target)][0]})"
        for name, targets in GRAPH.items()
        for target in sorted(targets)
        if layer_of(target) > layer_of(name)
    ]
    assert upward == []


def test_at_most_eight_modules_at_the_top():
    top = sorted(p.name for p in PACKAGE.glob("*.py"))
    assert len(top) <= MAX_TOP_LEVEL, top


# The rule catalogue ----------------------------------------------------------------------------

_DEFINES = re.compile(r"(?:\b(?:define|_rule)\(|@(?:check|rule)\()\s*\"(SM\d{3})\"")


def declared_codes() -> dict:
    """``{module: codes}`` of every module that defines a code (``define("SM..."``, inherit's
    ``_rule("SM..."``, ``@check("SM..."``, the source checks' ``@rule("SM..."``), read from the text."""
    found: dict = {}
    for name, (path, _) in MODULES.items():
        codes = set(_DEFINES.findall(path.read_text()))
        if codes:
            found[name] = codes
    return found


def test_the_catalogue_names_every_module_that_defines_codes():
    from smdl import rules

    declared = declared_codes()
    assert set(rules.CATALOGUE) == set(declared)
    assert len(rules.CATALOGUE) == len(set(rules.CATALOGUE))


def test_every_declared_code_is_registered_by_the_catalogue():
    from smdl import rules

    codes = {code for found in declared_codes().values() for code in found}
    assert {rule.code for rule in rules.all_rules()} == codes
    assert len(codes) > 40


def test_the_registry_imports_none_of_its_users():
    assert GRAPH["smdl.rules"] <= {"smdl.rules.diagnostics"}


def test_get_loads_a_rule_by_its_code():
    import subprocess
    import sys

    probe = "from smdl import rules; print(rules.get('SM110').name, rules.get('SM205').name)"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60)
    assert done.stdout.split() == ["duplicate-name", "unread-argument"]
    with pytest.raises(KeyError):
        from smdl import rules

        rules.get("SM999")


def test_sm001_to_sm005_are_defined_in_one_module():
    declared = declared_codes()
    gates = [name for name, codes in declared.items() if codes & {"SM001", "SM002", "SM003", "SM004", "SM005"}]
    assert gates == ["smdl.rules.gates"]
    assert declared["smdl.rules.gates"] == {"SM001", "SM002", "SM003", "SM004", "SM005"}


def test_the_docs_code_table_is_made_by_the_registry():
    from smdl import rules

    text = (ROOT / "docs" / "commands" / "validate.md").read_text()
    start = text.index("checks it. -->\n") + len("checks it. -->\n")
    end = text.index("<!-- end of the code table -->")
    assert text[start:end] == rules.markdown_table()


def test_layers_name_real_packages():
    for _, prefixes in LAYERS:
        for prefix in prefixes:
            assert prefix in MODULES, prefix
    assert all(Path(p).exists() for p, _ in MODULES.values())


def test_only_the_validation_service_calls_the_pipeline_stages():
    """One door into validation: outside ``smdl.validate`` no module imports the stages behind
    :class:`smdl.validate.Session` (the flat pipeline and the ``--parent`` merge)."""
    stages = {"smdl.validate.pipeline": {"validate_text", "validate_path", "validate_file", "composed", "analyse"},
              "smdl.validate.parent": {"validate_file"}}
    doors = []
    for path in sorted((ROOT / "smdl").rglob("*.py")):
        if path.parent == ROOT / "smdl" / "validate":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module in stages:
                used = {alias.name for alias in node.names} & stages[node.module]
                doors.extend(f"{path.relative_to(ROOT)} imports {node.module}.{name}" for name in sorted(used))
            elif isinstance(node, ast.ImportFrom) and node.module == "smdl.validate":
                if {alias.name for alias in node.names} & {"pipeline", "parent"}:
                    doors.append(f"{path.relative_to(ROOT)} imports a stage module of smdl.validate")
    assert doors == []
