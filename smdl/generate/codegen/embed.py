"""The runtime modules a generated executor carries, joined into one module by their syntax trees.

Each module is parsed with ``ast``; its imports are taken by node (however they are
wrapped), merged and written once at the top, and its other top-level statements are
copied by their line ranges, with the comments above them. Imports from smdl itself are
dropped: what they name is embedded earlier in the same file. Checked as it goes: a name
defined twice, or an smdl name that is imported but not embedded, is an error here and
not a broken executor.
"""

from __future__ import annotations

import ast
import importlib
from collections.abc import Iterable, Sequence
from pathlib import Path

# (module, names to take or None for all), in dependency order.
RUNTIME: tuple[tuple[str, tuple[str, ...] | None], ...] = (
    ("smdl.exit_codes", None),
    ("smdl.fileio", ("same_file",)),
    ("smdl.runtime.text", None),
    ("smdl.runtime.table", None),
    ("smdl.runtime.experiment", None),
    ("smdl.runtime.keyed", None),
    ("smdl.runtime.declared", None),
    ("smdl.runtime.loading", None),
    ("smdl.runtime.prepare", None),
    ("smdl.runtime.events", None),
    ("smdl.runtime.send", None),
    ("smdl.runtime.loop", None),
    ("smdl.runtime.terminal", None),
    ("smdl.runtime.driver", None),
)


class Part:
    """One module to embed: its dotted name, its source text and the names to take (None: all)."""

    __slots__ = ("module", "names", "text")

    def __init__(self, module: str, text: str, names: Sequence[str] | None = None) -> None:
        self.module = module
        self.text = text
        self.names = tuple(names) if names is not None else None


def runtime_parts(more: Sequence[str] = ()) -> list[Part]:
    """The shipped runtime modules, read from where smdl is installed; ``more`` (whole modules)
    are embedded after them (a composite executor's tree engine)."""
    parts = []
    for module, names in (*RUNTIME, *((name, None) for name in more)):
        path = importlib.import_module(module).__file__
        assert path is not None
        parts.append(Part(module, Path(path).read_text(encoding="utf-8"), names))
    return parts


def defined_names(node: ast.stmt) -> list[str]:
    """The module-level names a top-level statement binds (defs, classes, assignments)."""
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [node.name]
    targets = node.targets if isinstance(node, ast.Assign) else [node.target] if isinstance(
        node, (ast.AnnAssign, ast.AugAssign)) else []
    return [n.id for target in targets for n in ast.walk(target) if isinstance(n, ast.Name)]


def _is_docstring(node: ast.stmt) -> bool:
    return isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)


def _used_names(nodes: Iterable[ast.stmt]) -> set[str]:
    return {n.id for node in nodes for n in ast.walk(node) if isinstance(n, ast.Name)}


class _Imports:
    """The merged import block: ``import x`` lines, then ``from m import a, b`` per module."""

    def __init__(self) -> None:
        self.plain: set[tuple[str, str | None]] = set()
        self.froms: dict[str, set[tuple[str, str | None]]] = {}

    def add(self, node: ast.Import | ast.ImportFrom, keep: set[str] | None) -> None:
        for alias in node.names:
            bound = alias.asname or alias.name.split(".")[0]
            if keep is not None and bound not in keep:
                continue
            if isinstance(node, ast.Import):
                self.plain.add((alias.name, alias.asname))
            else:
                self.froms.setdefault(node.module or "", set()).add((alias.name, alias.asname))

    def source(self) -> str:
        def spelled(name: str, asname: str | None) -> str:
            return f"{name} as {asname}" if asname else name

        lines = [f"import {spelled(*item)}" for item in sorted(self.plain, key=lambda i: (i[0], i[1] or ""))]
        for module in sorted(self.froms):
            names = sorted(self.froms[module], key=lambda i: (i[0], i[1] or ""))
            lines.append(f"from {module} import {', '.join(spelled(*item) for item in names)}")
        return "\n".join(lines) + "\n"


def _smdl_import(node: ast.stmt) -> bool:
    if isinstance(node, ast.ImportFrom):
        return node.level > 0 or (node.module or "").split(".")[0] == "smdl"
    return isinstance(node, ast.Import) and any(a.name.split(".")[0] == "smdl" for a in node.names)


def embed(parts: Sequence[Part], extra_imports: Iterable[str] = ()) -> str:
    """One module's source: the merged imports, then each part's statements in order.

    ``extra_imports`` are module names the caller's own code needs (``datetime``).
    Raises ValueError when the parts cannot be joined safely.
    """
    imports = _Imports()
    for name in extra_imports:
        imports.plain.add((name, None))
    defined: dict[str, str] = {}
    sections = []
    for part in parts:
        sections.append(_section(part, imports, defined))
    return imports.source() + "\n" + "\n\n\n".join(sections) + "\n"


def _section(part: Part, imports: _Imports, defined: dict[str, str]) -> str:
    tree = ast.parse(part.text)
    lines = part.text.splitlines()
    body = tree.body
    chosen = [
        node for node in body
        if not isinstance(node, (ast.Import, ast.ImportFrom)) and not (node is body[0] and _is_docstring(node))
        and (part.names is None or set(defined_names(node)) & set(part.names))
    ]
    missing = set(part.names or ()) - {name for node in chosen for name in defined_names(node)}
    if missing:
        raise ValueError(f"`{part.module}` defines no {', '.join(sorted(missing))}")
    keep = _used_names(chosen) if part.names is not None else None
    for node in body:
        if isinstance(node, ast.ImportFrom) and node.module == "__future__":
            continue  # embedded modules must also work without it (checked by compiling the executor)
        if _smdl_import(node):
            _check_smdl_import(part.module, node, defined)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            imports.add(node, keep)
    text = ""
    previous_end = 0
    blocky = True
    for node in body:
        start = previous_end
        previous_end = node.end_lineno or node.lineno
        if node not in chosen:
            continue
        for name in defined_names(node):
            if name in defined:
                raise ValueError(f"`{name}` is defined by both `{defined[name]}` and `{part.module}`")
            defined[name] = part.module
        block = isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef))
        text += ("\n\n\n" if block or blocky else "\n") + "\n".join(lines[start:previous_end]).strip("\n")
        blocky = block
    return f"# -- {part.module} " + "-" * max(3, 92 - len(part.module)) + text


def _check_smdl_import(module: str, node: ast.stmt, defined: dict[str, str]) -> None:
    if not isinstance(node, ast.ImportFrom) or node.level > 0:
        raise ValueError(f"`{module}`: embedded modules import smdl names with `from smdl.x import name` only")
    for alias in node.names:
        if alias.asname or alias.name not in defined:
            raise ValueError(f"`{module}` imports `{alias.name}` from `{node.module}`, which is not embedded before it")
