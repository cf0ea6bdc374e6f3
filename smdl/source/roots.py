"""Where a dotted module name lives under the source roots the user gave.

A root given with ``--source`` is searched as it is and below: every folder inside it
that is not itself a package (has no ``__init__.py``) may be a ``sys.path`` entry, so a
ROS workspace (``pkg/ros/src/pkg/...``) or a ``src/`` layout needs no configuration. A
folder named ``src`` may be one even with an ``__init__.py``: catkin's ``setup.py`` puts
``ros/src`` on the path whatever it holds, and a stray ``ros/src/__init__.py`` is common.
The folders are walked once per run, lazily, and the result is an index from module
name to files.
"""

from __future__ import annotations

import os

# Folders never searched (virtual environments, VCS data, build output).
_SKIP = frozenset({".git", ".hg", ".svn", ".tox", ".nox", ".venv", "venv", "node_modules", "__pycache__", "build", "dist"})


class ModuleFile:
    """A module found under a root: its file, and the root it was found from."""

    __slots__ = ("name", "path", "root", "package", "rank")

    def __init__(self, name: str, path: str, root: str, package: bool, rank=()):
        self.name = name
        self.path = path  # reachable from the working directory: the root joined with the relative path
        self.root = root
        self.package = package  # an ``__init__.py``: relative imports resolve inside it
        self.rank = rank  # (root given first, shallowest root, path): the first candidate wins

    def __repr__(self) -> str:
        return f"ModuleFile({self.name!r}, {self.path!r})"


class SourceRoots:
    """The index of every module under the given roots (built on first use)."""

    def __init__(self, roots):
        self.roots = [str(r) for r in roots]
        self._index: dict[str, list[ModuleFile]] | None = None
        self._folders: dict[str, int | None] = {}  # every folder walked -> its mtime then

    def find(self, module: str) -> ModuleFile | None:
        """The file of ``module``, or None; with several candidates, the shallowest root wins."""
        if not isinstance(module, str) or not module or not all(p.isidentifier() for p in module.split(".")):
            return None
        found = self.index().get(module)
        return found[0] if found else None

    def index(self) -> dict[str, list[ModuleFile]]:
        if self._index is None:
            index: dict[str, list[ModuleFile]] = {}
            for order, root in enumerate(self.roots):
                self._folders[root] = _mtime(root)
                _walk(root, order, index, self._folders)
            for candidates in index.values():
                candidates.sort(key=lambda m: m.rank)
            self._index = index
        return self._index


    def unchanged(self) -> bool:
        """Whether no module can have been added, removed or renamed since the index was built."""
        return all(_mtime(folder) == mtime for folder, mtime in self._folders.items())


def _mtime(folder):
    try:
        return os.stat(folder).st_mtime_ns
    except OSError:
        return None


def _walk(top: str, order: int, index: dict, folders: dict) -> None:
    """Add every module below ``top`` to ``index``, under each folder it can be imported from.

    A folder can be a root when it is ``top`` itself or is not a package (no
    ``__init__.py``); the walk is top-down, so that is known for every parent.
    """
    packages = set()
    for folder, dirs, files in os.walk(top):
        folders[folder] = _mtime(folder)
        dirs[:] = sorted(d for d in dirs if d not in _SKIP and not d.startswith("."))
        rel = os.path.relpath(folder, top)
        parts = () if rel == "." else tuple(rel.split(os.sep))
        if "__init__.py" in files:
            packages.add(parts)
        valid = [p.isidentifier() for p in parts]
        # the first index from which every folder name is an identifier
        first = len(parts)
        while first > 0 and valid[first - 1]:
            first -= 1
        # the folders this one's modules can be imported from: not inside a package, but a
        # folder named `src` always can be (a stray `ros/src/__init__.py` of a catkin package)
        starts = [
            (start, os.path.join(top, *parts[:start]) if start else top)
            for start in range(first, len(parts) + 1)
            if not (start > 0 and parts[:start] in packages and parts[start - 1] != "src")
        ]
        for filename in sorted(files):
            if not filename.endswith(".py"):
                continue
            stem = filename[:-3]
            if not stem.isidentifier():
                continue
            names = parts if stem == "__init__" else (*parts, stem)
            path = os.path.join(folder, filename)
            for start, root in starts:
                module_parts = names[start:]
                if not module_parts:
                    continue
                rank = (order, start, path)
                module = ModuleFile(".".join(module_parts), path, root, stem == "__init__", rank)
                index.setdefault(module.name, []).append(module)
