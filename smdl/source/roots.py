"""Where a dotted module name lives under the source roots the user gave.

A root given with ``--source`` is searched as it is and below: every folder inside it
that is not itself a package (has no ``__init__.py``) may be a ``sys.path`` entry, so a
ROS workspace (``pkg/ros/src/pkg/...``) or a ``src/`` layout needs no configuration. A
folder named ``src`` may be one even with an ``__init__.py``: catkin's ``setup.py`` puts
``ros/src`` on the path whatever it holds, and a stray ``ros/src/__init__.py`` is common.
The folders are walked once per run, lazily; a module name is then looked up among the
folders that hold a file or package of its last name, as a full index of every module
under the roots would give it (built only for a did-you-mean).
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


class _Folder:
    """A folder walked under a root: where it is, and the starts its modules can be imported from."""

    __slots__ = ("path", "top", "order", "parts", "starts", "files")

    def __init__(self, path: str, top: str, order: int, parts: tuple, starts: frozenset, files: list):
        self.path = path
        self.top = top
        self.order = order
        self.parts = parts  # its folder names below ``top``
        self.starts = starts  # each ``start``: the folder ``top/parts[:start]`` may be a ``sys.path`` entry
        self.files = files  # its ``*.py`` files with identifier stems, sorted

    def module(self, name: str, start: int, filename: str) -> ModuleFile:
        path = os.path.join(self.path, filename)
        root = os.path.join(self.top, *self.parts[:start]) if start else self.top
        return ModuleFile(name, path, root, filename == "__init__.py", (self.order, start, path))


class SourceRoots:
    """The modules under the given roots: the folders are walked once (on first use), each name found on demand."""

    def __init__(self, roots):
        self.roots = [str(r) for r in roots]
        self._index: dict[str, list[ModuleFile]] | None = None
        self._folders: dict[str, int | None] = {}  # every folder walked -> its mtime then
        self._by_stem: dict[str, list[_Folder]] | None = None  # `x` -> the folders holding `x.py`
        self._by_name: dict[str, list[_Folder]] = {}  # `x` -> the folders named `x` holding `__init__.py`
        self._listing: list[_Folder] = []
        self._found: dict[str, ModuleFile | None] = {}

    def find(self, module: str) -> ModuleFile | None:
        """The file of ``module``, or None; with several candidates, the shallowest root wins."""
        if not isinstance(module, str) or not module or not all(p.isidentifier() for p in module.split(".")):
            return None
        if module not in self._found:
            self._found[module] = self._best(module)
        return self._found[module]

    def _best(self, module: str) -> ModuleFile | None:
        """What ``index()[module][0]`` is, from the folders that can hold it: a file ``x.py`` or a package ``x``."""
        by_stem = self._walked()
        parts = tuple(module.split("."))
        best = None
        for folder, start, filename in (
            *((f, len(f.parts) - len(parts) + 1, f"{parts[-1]}.py") for f in by_stem.get(parts[-1], ())),
            *((f, len(f.parts) - len(parts), "__init__.py") for f in self._by_name.get(parts[-1], ())),
        ):
            if start not in folder.starts or folder.parts[start:] != parts[: len(folder.parts) - start]:
                continue
            rank = (folder.order, start, os.path.join(folder.path, filename))
            if best is None or rank < best[0]:
                best = (rank, folder, start, filename)
        return best[1].module(module, best[2], best[3]) if best is not None else None

    def index(self) -> dict[str, list[ModuleFile]]:
        """Every module name under the roots -> its candidate files, the one :meth:`find` gives first."""
        if self._index is None:
            self._walked()
            index: dict[str, list[ModuleFile]] = {}
            for folder in self._listing:
                for filename in folder.files:
                    stem = filename[:-3]
                    names = folder.parts if stem == "__init__" else (*folder.parts, stem)
                    for start in sorted(folder.starts):
                        if start < len(names):
                            module = folder.module(".".join(names[start:]), start, filename)
                            index.setdefault(module.name, []).append(module)
            for candidates in index.values():
                candidates.sort(key=lambda m: m.rank)
            self._index = index
        return self._index

    def _walked(self) -> dict[str, list[_Folder]]:
        if self._by_stem is None:
            self._by_stem = {}
            for order, root in enumerate(self.roots):
                self._folders[root] = _mtime(root)
                _walk(root, order, self)
        return self._by_stem

    def unchanged(self) -> bool:
        """Whether no module can have been added, removed or renamed since the folders were walked."""
        return all(_mtime(folder) == mtime for folder, mtime in self._folders.items())


def _mtime(folder):
    try:
        return os.stat(folder).st_mtime_ns
    except OSError:
        return None


def _listdir(folder: str):
    """``(sub-folders, other names)`` of ``folder`` as ``os.walk`` sees them; None when it cannot be listed.

    Symbolic links to folders are listed but not followed (``os.walk``'s default).
    """
    dirs, files = [], []
    try:
        with os.scandir(folder) as entries:
            for entry in entries:
                try:
                    is_dir = entry.is_dir()
                except OSError:
                    is_dir = False
                if not is_dir:
                    files.append(entry.name)
                elif entry.name not in _SKIP and not entry.name.startswith("."):
                    try:
                        followed = not entry.is_symlink()
                    except OSError:
                        followed = True
                    dirs.append((entry.name, followed))
    except OSError:
        return None
    return dirs, files


def _walk(top: str, order: int, roots: SourceRoots) -> None:
    """Record every folder below ``top`` with its modules, and the folders each can be imported from.

    A folder can be a root when it is ``top`` itself or is not a package (no
    ``__init__.py``); the walk is top-down, so that is known for every parent.
    """
    packages = set()
    by_stem, by_name, folders = roots._by_stem, roots._by_name, roots._folders
    assert by_stem is not None
    pending: list[tuple[str, tuple]] = [(top, ())]
    while pending:
        folder, parts = pending.pop()
        listed = _listdir(folder)
        if listed is None:
            continue
        dirs, files = listed
        folders[folder] = _mtime(folder)
        if "__init__.py" in files:
            packages.add(parts)
        modules = sorted(f for f in files if f.endswith(".py") and f[:-3].isidentifier())
        if modules:
            starts = _starts(parts, packages)
            if starts:
                record = _Folder(folder, top, order, parts, starts, modules)
                roots._listing.append(record)
                for filename in modules:
                    if filename != "__init__.py":
                        by_stem.setdefault(filename[:-3], []).append(record)
                    elif parts:
                        by_name.setdefault(parts[-1], []).append(record)
        for name, followed in sorted(dirs, reverse=True):
            if followed:
                pending.append((os.path.join(folder, name), (*parts, name)))


def _starts(parts: tuple, packages: set) -> frozenset:
    """Each ``start`` from which the folder ``parts`` can be imported: ``parts[:start]`` a possible path entry."""
    # the first index from which every folder name is an identifier
    first = len(parts)
    while first > 0 and parts[first - 1].isidentifier():
        first -= 1
    # not inside a package, but a folder named `src` always can be (a stray `ros/src/__init__.py`
    # of a catkin package)
    return frozenset(
        start for start in range(first, len(parts) + 1)
        if not (start > 0 and parts[:start] in packages and parts[start - 1] != "src")
    )
