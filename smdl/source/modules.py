"""One user module read with ``ast`` (never imported): its classes and imported names.

A module is parsed once per run however many states name it (see
:class:`smdl.source.project.Project`); a file that cannot be read or parsed is kept
with the reason, so the check can say so once instead of guessing.
"""

from __future__ import annotations

import ast
import re

from smdl.source.roots import ModuleFile

_OTHER_BREAKS = re.compile("[\x0b\x0c\x1c-\x1e]")


class Module:
    """The names a module defines at top level, as far as they can be known statically."""

    __slots__ = ("file", "tree", "error", "error_line", "classes", "imports", "stars", "bound", "exports", "dynamic", "lines", "literal")

    def __init__(self, file: ModuleFile):
        self.file = file
        self.tree: ast.Module | None = None
        self.error: str | None = None  # why the file could not be read or parsed
        self.error_line = 0
        self.classes: dict[str, list[ast.ClassDef]] = {}
        self.imports: dict[str, tuple[str, str | None]] = {}  # local name -> (module, attribute or None)
        self.stars: list[str] = []  # modules imported with `from M import *`
        self.bound: dict[str, ast.expr | None] = {}  # other top-level names (value when a plain assignment)
        self.exports: list[str] | None = None  # a literal `__all__`
        self.dynamic = False  # a module `__getattr__`, or `globals()` written: any name may exist
        self.lines: list[str] = []
        self.literal = False  # ASCII text whose `lines` are the parser's lines: a name appears in it as it is spelt

    def mentions(self, node: ast.stmt, word: str) -> bool:
        """Whether ``word`` may occur in the source of ``node`` (its decorators included); False
        only when it certainly does not, so what it does not mention needs no walk."""
        if not self.literal:
            return True
        start = min([node.lineno, *(d.lineno for d in getattr(node, "decorator_list", ()))])
        end = node.end_lineno or len(self.lines)
        return any(word in line for line in self.lines[start - 1 : end])

    @property
    def name(self) -> str:
        return self.file.name

    def column(self, node: ast.stmt) -> int:
        """1-based character column of ``node`` (ast gives UTF-8 byte offsets)."""
        line = self.lines[node.lineno - 1] if 0 < node.lineno <= len(self.lines) else ""
        return len(line.encode("utf-8")[: node.col_offset].decode("utf-8", "replace")) + 1


def read_module(file: ModuleFile) -> Module:
    """Read and parse ``file``; problems are recorded in the result, never raised."""
    module = Module(file)
    from smdl.language.read import read_regular

    try:
        data = read_regular(file.path)
    except (OSError, ValueError) as exc:
        module.error = f"cannot be read ({getattr(exc, 'strerror', None) or exc.__class__.__name__})"
        return module
    try:
        tree = ast.parse(data, filename=file.path)
    except SyntaxError as exc:
        module.error = f"cannot be parsed (line {exc.lineno or 0}: {str(exc.msg).rstrip('.')})"
        module.error_line = exc.lineno or 0
        return module
    except (ValueError, UnicodeDecodeError, RecursionError, MemoryError) as exc:
        module.error = f"cannot be parsed ({exc.__class__.__name__})"
        return module
    module.tree = tree
    text = data.decode("utf-8", "replace")
    module.lines = text.splitlines()
    # splitlines also breaks at \v, \f and \x1c-\x1e, which end no line for the parser
    module.literal = text.isascii() and not _OTHER_BREAKS.search(text)
    _collect(module, tree.body)
    return module


def _collect(module: Module, body) -> None:
    for node in body:
        if isinstance(node, ast.ClassDef):
            module.classes.setdefault(node.name, []).append(node)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.asname:
                    module.imports[alias.asname] = (alias.name, None)
                else:
                    top = alias.name.split(".")[0]
                    module.imports[top] = (top, None)
        elif isinstance(node, ast.ImportFrom):
            source = absolute(module.file, node.module, node.level)
            for alias in node.names:
                if alias.name == "*":
                    module.stars.append(source or "")
                else:
                    module.imports[alias.asname or alias.name] = (source or "", alias.name)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            module.bound[node.name] = None
            if node.name == "__getattr__":
                module.dynamic = True
        elif isinstance(node, (ast.Assign, ast.AnnAssign, ast.AugAssign)):
            _assignment(module, node)
        elif isinstance(node, (ast.If, ast.Try, ast.With)):
            for part in _blocks(node):
                _collect(module, part)
        elif isinstance(node, ast.Expr) and _writes_globals(node.value):
            module.dynamic = True


def _blocks(node):
    if isinstance(node, ast.If):
        return [node.body, node.orelse]
    if isinstance(node, ast.With):
        return [node.body]
    handlers = [h.body for h in node.handlers]
    return [node.body, *handlers, node.orelse, node.finalbody]


def _assignment(module: Module, node) -> None:
    targets = node.targets if isinstance(node, ast.Assign) else [node.target]
    value = node.value if not isinstance(node, ast.AugAssign) else None
    for target in targets:
        if isinstance(target, ast.Subscript) and _writes_globals(target):
            module.dynamic = True
        for name in _names(target):
            module.bound[name] = value if isinstance(target, ast.Name) and len(targets) == 1 else None
            if name == "__all__":
                module.exports = _literal_names(value) if isinstance(node, ast.Assign) else None


def _names(target):
    if isinstance(target, ast.Name):
        yield target.id
    elif isinstance(target, (ast.Tuple, ast.List)):
        for item in target.elts:
            yield from _names(item)


def _literal_names(node):
    try:
        value = ast.literal_eval(node) if node is not None else None
    except (ValueError, TypeError, SyntaxError, MemoryError, RecursionError):
        return None
    if isinstance(value, (list, tuple)) and all(isinstance(v, str) for v in value):
        return list(value)
    return None


def _writes_globals(node) -> bool:
    """``globals().update(...)`` / ``globals()[k] = v`` style code: names appear at run time."""
    for sub in ast.walk(node):
        if isinstance(sub, ast.Call) and isinstance(sub.func, ast.Name) and sub.func.id in ("globals", "setattr"):
            return True
    return False


def absolute(file: ModuleFile, name: str | None, level: int) -> str | None:
    """The absolute module name of ``from <level dots><name> import ...`` in ``file``."""
    if not level:
        return name
    package = file.name.split(".") if file.package else file.name.split(".")[:-1]
    if level - 1 > len(package):
        return None
    base = package[: len(package) - (level - 1)]
    parts = [*base, *([name] if name else [])]
    return ".".join(parts) if parts else None
