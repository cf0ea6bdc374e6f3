"""Where the source roots come from: ``--source DIR`` options, else ``[tool.smdl] source``.

The table is read from the nearest ``pyproject.toml`` that has one, searching upwards
from the first spec path (or the working directory), as ruff and others find their
configuration; its entries are relative to that file's folder.
"""

from __future__ import annotations

import os


class ConfigError(Exception):
    """A bad ``--source`` or ``[tool.smdl] source``: a usage error (exit 2), said by the caller."""


def source_roots(options, paths) -> list:
    """The roots to use (possibly none); bad ones raise :class:`ConfigError` (a usage error, exit 2).

    Both ways into ``smdl validate`` (the click command and the start-up fast path of
    :mod:`smdl.entry`) take their roots from here, so a plain ``smdl validate FILE`` and
    ``--specs-only`` honour ``[tool.smdl] source`` as every other form does.
    """
    if options:
        return [_directory(root, "--source") for root in options]
    found = find_config(_start(paths))
    if found is None:
        return []
    path, entries = found
    base = os.path.dirname(path)
    return [_directory(_shown(os.path.join(base, entry)), f"`[tool.smdl] source` in {path}") for entry in entries]


def find_config(start: str):
    """``(pyproject path, source entries)`` of the nearest pyproject.toml with ``[tool.smdl]``, or None."""
    folder = os.path.abspath(start)
    while True:
        candidate = os.path.join(folder, "pyproject.toml")
        if os.path.isfile(candidate):
            table = _tool_table(candidate)
            if table is not None:
                return _shown(candidate), _entries(table, candidate)
        parent = os.path.dirname(folder)
        if parent == folder:
            return None
        folder = parent


def _tool_table(path: str):
    import tomli

    from smdl.language.read import read_regular

    try:
        data = tomli.loads(read_regular(path).decode("utf-8"))
    except (OSError, tomli.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"cannot read {_shown(path)}: {exc}") from None
    tool = data.get("tool")
    table = tool.get("smdl") if isinstance(tool, dict) else None
    return table if isinstance(table, dict) else None


def _entries(table: dict, path: str) -> list:
    value = table.get("source", [])
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"`[tool.smdl] source` in {_shown(path)} must be a folder or an array of folders")
    return value


def _start(paths) -> str:
    for path in paths:
        if path != "-":
            return path if os.path.isdir(path) else (os.path.dirname(path) or ".")
    return "."


def _directory(path: str, origin: str) -> str:
    if not os.path.isdir(path):
        raise ConfigError(f"source folder `{path}` (from {origin}) is not a directory")
    return path


def _shown(path: str) -> str:
    """``path`` relative to the working directory when it is below it, as reports show paths."""
    try:
        relative = os.path.relpath(path)
    except ValueError:  # another drive on Windows
        return path
    return path if relative.startswith("..") and os.path.isabs(path) else relative
