"""Which files a validate run looks at: directory search, one visit per real file.

Paths named on the command line are taken as given (the reader refuses what is not
a regular file); directories are searched recursively for ``*.toml`` and
``*.toml.<site>`` files, skipping folders no spec lives in and anything that is not
a regular file (a FIFO met in a walk is never opened). A file reached twice — named
twice, named and found in a directory, through a symbolic link or a hard link — is
validated once, under the first name it was reached by.
"""

from __future__ import annotations

import os

STDIN = "-"

# Folders never searched when a directory is given.
SKIP_DIRS = frozenset(
    {".git", ".hg", ".svn", ".tox", ".nox", ".venv", "venv", "node_modules", "__pycache__", "build", "dist"}
)


class Found:
    """A file to check: its path as reported, and whether it was named (not found in a walk)."""

    __slots__ = ("path", "explicit")

    def __init__(self, path: str, explicit: bool):
        self.path = path
        self.explicit = explicit

    def __repr__(self) -> str:
        return f"Found({self.path!r}, explicit={self.explicit})"


def discover(paths, skipped: list):
    """Yield a :class:`Found` per real file to check; non-regular files met in walks go to ``skipped``."""
    seen: set = set()
    for path in paths:
        explicit = path == STDIN or not os.path.isdir(path)
        for candidate in [path] if explicit else walk(path, skipped):
            identity = file_identity(candidate)
            if identity in seen:
                continue
            seen.add(identity)
            yield Found(candidate, explicit)


def walk(directory: str, skipped: list):
    """Spec candidates under ``directory``, sorted; non-regular candidates are appended to ``skipped``."""
    for root, dirs, files in os.walk(directory):
        dirs[:] = sorted(d for d in dirs if d not in SKIP_DIRS and not d.startswith("."))
        for filename in sorted(files):
            if not is_spec_candidate(filename):
                continue
            path = os.path.join(root, filename)
            if _is_regular(path):
                yield path
            else:
                skipped.append(path)


def file_identity(path: str):
    """What makes two paths the same file: device and inode, else the normalised real path."""
    if path == STDIN:
        return STDIN
    try:
        info = os.stat(path)
    except (OSError, ValueError):
        try:
            return ("path", os.path.realpath(path))
        except (OSError, ValueError):
            return ("path", path)
    return ("inode", info.st_dev, info.st_ino)


def is_spec_candidate(filename: str) -> bool:
    """Whether a file found in a directory may be a spec: a name some dialect claims
    (``*.toml``, a ``*.toml.<site>`` variant, ``*.yaml``, ``*.yml``)."""
    from smdl.language.dialects import for_path

    return for_path(os.path.basename(filename)) is not None


def _is_regular(path: str) -> bool:
    from smdl.language.read import is_regular_file

    return is_regular_file(path)
