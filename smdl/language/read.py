"""Stage 1: read a spec's bytes and decode them to text.

A file that cannot be read or decoded becomes an SM001 diagnostic, never an
exception; ``io_error`` tells the CLI that the exit code must be 2 (missing file,
permission denied) rather than 1 (a finding about the content).
"""

from __future__ import annotations

import errno
import os
import stat

from smdl.rules.diagnostics import FILE
from smdl.rules.gates import UNREADABLE

_BOM = "\ufeff"


class Source:
    """A decoded spec: the name to report it under and its text."""

    __slots__ = ("path", "text")

    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text


def read_path(path: str):
    """Read a file: ``(Source | None, diagnostics, io_error)``."""
    data, diagnostics, io_error = read_bytes(path)
    if data is None:
        return None, diagnostics, io_error
    return (*decode(path, data), False)


MAX_BYTES = 64 * 1024 * 1024  # no spec, module or pyproject.toml comes near; a runaway file stops here


class NotReadable(OSError):
    """A file smdl refuses to read (not a regular file, or too large); ``strerror`` says why."""

    def __str__(self) -> str:
        return str(self.strerror)


def read_regular(path, limit: int | None = None) -> bytes:
    """The bytes of the regular file ``path`` (symbolic links followed): the one reading rule of smdl.

    Anything else (a FIFO, a device such as ``/dev/zero``, a socket, a folder) raises
    :class:`NotReadable` before it is read: opening a FIFO with no writer would block
    forever, and a device can be endless. The file is opened non-blocking and checked
    again, so a FIFO swapped in after the first check cannot block either; more than
    ``limit`` bytes (default :data:`MAX_BYTES`) is refused without reading further.
    Other failures raise the usual :class:`OSError` (ValueError for a NUL in the name).
    """
    path = os.fspath(path)
    limit = MAX_BYTES if limit is None else limit
    kind = _not_regular(os.stat(path).st_mode)
    if kind is None:
        flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
        with os.fdopen(os.open(path, flags), "rb") as handle:
            kind = _not_regular(os.fstat(handle.fileno()).st_mode)
            if kind is None:
                data = handle.read(limit + 1)
                if len(data) > limit:
                    raise NotReadable(errno.EFBIG, f"larger than {limit:,} bytes, the most smdl reads from one file", path)
                return data
    raise NotReadable(errno.EINVAL, f"not a regular file but {kind}", path)


def read_bytes(path: str):
    """A regular file's bytes: ``(bytes | None, diagnostics, io_error)`` (see :func:`read_regular`)."""
    try:
        return read_regular(path), [], False
    except NotReadable as exc:
        hint = " (use - to read standard input)" if exc.errno == errno.EINVAL else ""
        return None, [UNREADABLE(f"Cannot read file: {exc.strerror}{hint}", anchor=FILE, position=(1, 1, 1, 1))], True
    except (OSError, ValueError) as exc:  # ValueError: a NUL character in the name
        reason = getattr(exc, "strerror", None) or str(exc) or exc.__class__.__name__
        return None, [UNREADABLE(f"Cannot read file: {reason}", anchor=FILE, position=(1, 1, 1, 1))], True


def is_regular_file(path: str) -> bool:
    """Whether ``path`` is a regular file (symbolic links followed), without opening it."""
    try:
        return _not_regular(os.stat(path).st_mode) is None
    except (OSError, ValueError):
        return False


def _not_regular(mode: int):
    """``None`` for a regular file, else what it is, for the message."""
    if stat.S_ISREG(mode):
        return None
    for test, kind in _KINDS:
        if test(mode):
            return kind
    return "a special file"


_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a named pipe (FIFO)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def read_stdin(name: str, stream):
    """Read a spec from a binary stream (stdin): ``(Source | None, diagnostics, io_error)``."""
    try:
        data = stream.read()
    except OSError as exc:
        return None, [UNREADABLE(f"Cannot read standard input: {exc}", anchor=FILE, position=(1, 1, 1, 1))], True
    return (*decode(name, data), False)


def decode(path: str, data: bytes):
    """Decode UTF-8 (a leading BOM dropped): ``(Source | None, diagnostics)``."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, column = _byte_position(data, exc.start)
        message = f"File is not UTF-8 text: byte 0x{data[exc.start]:02X} at offset {exc.start} cannot be decoded"
        return None, [UNREADABLE(message, anchor=FILE, position=(line, column, line, column + 1))]
    if text.startswith(_BOM):
        text = text[1:]
    return Source(path, text), []


def _byte_position(data: bytes, offset: int):
    """1-based line and character column of byte ``offset`` (the valid prefix decodes)."""
    prefix = data[:offset]
    line = prefix.count(b"\n") + 1
    last_line = prefix[prefix.rfind(b"\n") + 1 :]
    if last_line.startswith(b"\xef\xbb\xbf") and line == 1:
        last_line = last_line[3:]
    return line, len(last_line.decode("utf-8", errors="replace")) + 1
